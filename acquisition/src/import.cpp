#include "tlsbim/acquisition/import.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/e57_io.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/point_file.hpp"

namespace tlsbim::acq {
namespace {

namespace fs = std::filesystem;

double median_of(std::vector<float>& r) {
  if (r.empty()) return 0.0;
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
  return static_cast<double>(r[r.size() / 2]);
}

// The median distance from the scanner of a strided sample of the points.
double median_range(const PointCloud& cloud) {
  std::vector<float> r;
  const std::size_t stride = std::max<std::size_t>(1, cloud.size() / 20000);
  for (std::size_t i = 0; i < cloud.size(); i += stride) r.push_back(cloud.points[i].norm());
  return median_of(r);
}

std::string units_hint(double median_m, double scale) {
  char b[256];
  if (median_m > 0.0 && scale >= 0.999) {
    std::snprintf(b, sizeof b, "the median range is %.0f m, not a room-scale scan in metres: is the file in millimetres? pass --units mm", median_m);
  } else {
    std::snprintf(b, sizeof b, "the median range is %.4g m with the units given: pass the file's units with --units (m, mm, cm, ft, in)", median_m);
  }
  return b;
}

Status check_station(const ImportedStation& st, const ImportOptions& options) {
  if (st.points == 0) {
    return make_error(Errc::invalid_data, st.source + ": no valid point (" + std::to_string(st.records) + " records, " + std::to_string(st.invalid) +
                                              " flagged invalid, " + std::to_string(st.non_finite) + " not finite)");
  }
  if (st.median_range_m < options.min_median_range_m || st.median_range_m > options.max_median_range_m) {
    return make_error(Errc::invalid_data, st.source + ": " + units_hint(st.median_range_m, options.scale_to_m));
  }
  return {};
}

// E57 scans go to their PCD chunk by chunk, so that a scan of any size is imported in
// bounded memory.
Status import_e57(const fs::path& file, const ImportOptions& options, SessionWriter& writer, ImportReport& report) {
  auto reader = E57Reader::open(file);
  if (!reader) return reader.error();
  if (reader->scans().empty()) return make_error(Errc::invalid_data, file.string() + ": the E57 file holds no scans (data3D is empty)");
  E57ReadOptions read_options;
  read_options.scale_to_m = options.scale_to_m;
  for (std::size_t k = 0; k < reader->scans().size(); ++k) {
    const E57ScanInfo& info = reader->scans()[k];
    ImportedStation st;
    st.index = static_cast<int>(report.stations.size());
    st.source = file.string() + " scan " + std::to_string(k) + " '" + info.name + "'";
    auto out = PcdStreamWriter::create(writer.dir() / scan_file_name(st.index));
    if (!out) return out.error();
    std::vector<float> ranges;
    const std::uint64_t stride = std::max<std::uint64_t>(1, info.records / 20000);
    std::uint64_t seen = 0;
    E57ScanCounts counts;
    Status read = reader->read_scan_chunks(k, read_options, [&](const PointCloud& chunk) -> Status {
      for (const auto& p : chunk.points) {
        if (seen++ % stride == 0) ranges.push_back(p.norm());
      }
      return out->append(chunk);
    }, &counts);
    if (!read) return read;
    st.records = counts.records;
    st.invalid = counts.invalid;
    st.non_finite = counts.non_finite;
    st.points = out->points();
    st.median_range_m = median_of(ranges);
    if (Status s = check_station(st, options); !s) return s;
    if (Status s = out->finish(); !s) return s;
    StationRecord record;
    record.index = st.index;
    record.source = st.source;
    record.scan_file = scan_file_name(st.index);
    record.points = static_cast<std::size_t>(st.points);
    st.file_pose = options.prior == ImportPrior::file && info.T_world_scan.has_value();
    if (st.file_pose) {
      record.T_world_scan_odometry = *info.T_world_scan;
      record.T_world_scan_odometry.translation() *= options.scale_to_m;
    }
    if (Status s = writer.put_station(record); !s) return s;
    report.stations.push_back(st);
  }
  return {};
}

}  // namespace

Result<double> parse_units(const std::string& units) {
  if (units == "m") return 1.0;
  if (units == "mm") return 0.001;
  if (units == "cm") return 0.01;
  if (units == "ft") return 0.3048;
  if (units == "in") return 0.0254;
  return make_error(Errc::invalid_argument, "--units '" + units + "': expected m, mm, cm, ft or in");
}

namespace {

Status check_import_arguments(const std::vector<fs::path>& files, const fs::path& session_dir) {
  if (files.empty()) return make_error(Errc::invalid_argument, "tlsbim import: no scan files given");
  if (session_dir.empty()) return make_error(Errc::invalid_argument, "tlsbim import: no session directory given (--out)");
  if (fs::exists(session_dir)) return make_error(Errc::invalid_argument, session_dir.string() + ": already exists; choose a new session directory");
  for (const auto& f : files) {
    if (!fs::is_regular_file(f)) return make_error(Errc::not_found, f.string() + ": no such file");
  }
  return {};
}

// Every scan of a PCD, PLY or PTX file, each a station.
Status import_point_file(const fs::path& file, const ImportOptions& options, SessionWriter& writer, ImportReport& report) {
  PointFileOptions read_options;
  read_options.scale_to_m = options.scale_to_m;
  return for_each_scan(file, read_options, [&](FileScan&& scan) -> Status {
    const std::string source = file.string() + (scan.label.empty() ? "" : " " + scan.label);
    ImportedStation st;
    st.index = static_cast<int>(report.stations.size());
    st.source = source;
    st.records = scan.records;
    st.invalid = scan.invalid;
    st.non_finite = scan.non_finite;
    st.points = scan.cloud_scan.size();
    st.median_range_m = median_range(scan.cloud_scan);
    if (Status s = check_station(st, options); !s) return s;
    StationRecord record;
    record.index = st.index;
    record.source = source;
    st.file_pose = options.prior == ImportPrior::file && scan.T_world_scan.has_value();
    record.T_world_scan_odometry = st.file_pose ? *scan.T_world_scan : Pose::Identity();
    if (Status s = writer.add_station(record, scan.cloud_scan); !s) return s;
    report.stations.push_back(st);
    return {};
  });
}

}  // namespace

Result<ImportReport> import_scans(const std::vector<fs::path>& files, const fs::path& session_dir, const ImportOptions& options,
                                  const ProgressOptions& progress_options) {
  if (Status s = check_import_arguments(files, session_dir); !s) return s.error();
  // Built beside the target and renamed into place when whole: a failed import leaves nothing.
  const fs::path target = fs::absolute(session_dir).lexically_normal();
  const fs::path partial = target.parent_path() / ("." + target.filename().string() + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(partial);
  struct Cleanup {
    fs::path dir;
    bool keep = false;
    ~Cleanup() {
      std::error_code ec;
      if (!keep) fs::remove_all(dir, ec);
    }
  } cleanup{partial};

  SessionManifest manifest;
  manifest.scene = "";
  manifest.acquisition = "import";
  manifest.created_utc = utc_now_iso8601();
  auto writer = SessionWriter::create(partial, manifest);
  if (!writer) return std::move(writer).error();

  ImportReport report;
  report.session = target;
  ProgressOptions po = progress_options;
  po.unit = "files";
  ProgressReporter progress("import", files.size(), po);
  for (const fs::path& file : files) {
    progress.set_label("import " + file.filename().string());
    auto format = detect_point_format(file);
    if (!format) return format.error();
    const Status s = *format == PointFormat::e57 ? import_e57(file, options, *writer, report) : import_point_file(file, options, *writer, report);
    if (!s) return s.error();
    progress.advance();
  }
  progress.finish();
  std::error_code ec;
  fs::rename(partial, target, ec);
  if (ec) return make_error(Errc::io_error, target.string() + ": cannot move the finished session into place: " + ec.message());
  cleanup.keep = true;
  return report;
}

}  // namespace tlsbim::acq

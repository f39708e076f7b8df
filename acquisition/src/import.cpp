#include "tlsbim/acquisition/import.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/point_file.hpp"

namespace tlsbim::acq {
namespace {

namespace fs = std::filesystem;

// The median distance from the scanner of a strided sample of the points.
double median_range(const PointCloud& cloud) {
  std::vector<float> r;
  const std::size_t stride = std::max<std::size_t>(1, cloud.size() / 20000);
  for (std::size_t i = 0; i < cloud.size(); i += stride) r.push_back(cloud.points[i].norm());
  if (r.empty()) return 0.0;
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
  return static_cast<double>(r[r.size() / 2]);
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

}  // namespace

Result<double> parse_units(const std::string& units) {
  if (units == "m") return 1.0;
  if (units == "mm") return 0.001;
  if (units == "cm") return 0.01;
  if (units == "ft") return 0.3048;
  if (units == "in") return 0.0254;
  return make_error(Errc::invalid_argument, "--units '" + units + "': expected m, mm, cm, ft or in");
}

Result<ImportReport> import_scans(const std::vector<fs::path>& files, const fs::path& session_dir, const ImportOptions& options,
                                  const ProgressOptions& progress_options) {
  if (files.empty()) return make_error(Errc::invalid_argument, "tlsbim import: no scan files given");
  if (session_dir.empty()) return make_error(Errc::invalid_argument, "tlsbim import: no session directory given (--out)");
  if (fs::exists(session_dir)) return make_error(Errc::invalid_argument, session_dir.string() + ": already exists; choose a new session directory");
  for (const auto& f : files) {
    if (!fs::is_regular_file(f)) return make_error(Errc::not_found, f.string() + ": no such file");
  }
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
  PointFileOptions read_options;
  read_options.scale_to_m = options.scale_to_m;
  for (const fs::path& file : files) {
    progress.set_label("import " + file.filename().string());
    Status read = for_each_scan(file, read_options, [&](FileScan&& scan) -> Status {
      const std::string source = file.string() + (scan.label.empty() ? "" : " " + scan.label);
      if (scan.cloud_scan.empty()) {
        return make_error(Errc::invalid_data, source + ": no valid point (" + std::to_string(scan.records) + " records, " + std::to_string(scan.invalid) +
                                                  " flagged invalid, " + std::to_string(scan.non_finite) + " not finite)");
      }
      ImportedStation st;
      st.index = static_cast<int>(report.stations.size());
      st.source = source;
      st.records = scan.records;
      st.invalid = scan.invalid;
      st.non_finite = scan.non_finite;
      st.points = scan.cloud_scan.size();
      st.median_range_m = median_range(scan.cloud_scan);
      if (st.median_range_m < options.min_median_range_m || st.median_range_m > options.max_median_range_m) {
        return make_error(Errc::invalid_data, source + ": " + units_hint(st.median_range_m, options.scale_to_m));
      }
      StationRecord record;
      record.index = st.index;
      record.source = source;
      st.file_pose = options.prior == ImportPrior::file && scan.T_world_scan.has_value();
      record.T_world_scan_odometry = st.file_pose ? *scan.T_world_scan : Pose::Identity();
      if (Status s = writer->add_station(record, scan.cloud_scan); !s) return s;
      report.stations.push_back(st);
      return {};
    });
    if (!read) return read.error();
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

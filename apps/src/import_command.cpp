// tlsbim import SCAN... --out SESSION: scan files into a session (acquisition/import.hpp).
// tlsbim export DIR --e57 OUT --ply OUT: the registered scans as E57 (one scan per station
// with its registered pose) and as PLY (each station in the world frame, and the merged cloud).
#include <cstdio>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "tlsbim/acquisition/import.hpp"
#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/e57_io.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/point_file.hpp"
#include "tlsbim/common/pose_json.hpp"

namespace tlsbim::app {
namespace {

namespace fs = std::filesystem;

struct RegisteredStation {
  int index = 0;
  Pose T_world_scan = Pose::Identity();
};

// The stations DIR/poses.json reports registered (verified), with their poses.
Result<std::vector<RegisteredStation>> registered_stations(const fs::path& poses_file) {
  auto doc = read_json(poses_file);
  if (!doc) return std::move(doc).error();
  const std::string where = poses_file.string();
  if (doc->value("source", "") != "registration") return make_error(Errc::invalid_data, where + ": not the poses.json of tlsbim register (source is not 'registration')");
  if (!doc->contains("stations") || !(*doc)["stations"].is_array()) return make_error(Errc::invalid_data, where + ": no stations list");
  std::vector<RegisteredStation> out;
  for (std::size_t i = 0; i < (*doc)["stations"].size(); ++i) {
    const auto& s = (*doc)["stations"][i];
    if (!s.value("registered", false)) {
      spdlog::warn("station {} is not registered ({}): left out of the export", s.value("index", -1), s.value("reason", "no reason given"));
      continue;
    }
    auto T = pose_from_json(s, "T_world_scan", where + ".stations[" + std::to_string(i) + "]");
    if (!T) return std::move(T).error();
    out.push_back({s.value("index", -1), *T});
  }
  if (out.empty()) return make_error(Errc::invalid_data, where + ": no registered station to export");
  return out;
}

}  // namespace

int run_import(const GlobalOptions& global, const ImportOptions& options) {
  acq::ImportOptions o;
  auto scale = acq::parse_units(options.units);
  if (!scale) return fail(scale.error());
  o.scale_to_m = *scale;
  if (options.prior == "file") o.prior = acq::ImportPrior::file;
  else if (options.prior == "identity") o.prior = acq::ImportPrior::identity;
  else return fail("--prior '" + options.prior + "': expected file or identity");
  std::vector<fs::path> files(options.scans.begin(), options.scans.end());
  ProgressOptions progress;
  progress.quiet = global.quiet;
  auto report = acq::import_scans(files, options.out, o, progress);
  if (!report) return fail(report.error());
  std::printf("tlsbim import: %zu stations into %s\n", report->stations.size(), report->session.c_str());
  for (const auto& s : report->stations) {
    std::printf("  station %-3d %s: %llu points", s.index, s.source.c_str(), static_cast<unsigned long long>(s.points));
    if (s.invalid > 0) std::printf(", %llu flagged invalid", static_cast<unsigned long long>(s.invalid));
    if (s.non_finite > 0) std::printf(", %llu NaN/Inf dropped", static_cast<unsigned long long>(s.non_finite));
    std::printf(", median range %.2f m, prior %s\n", s.median_range_m, s.file_pose ? "from the file" : "identity");
  }
  std::printf("  next          tlsbim register %s\n", report->session.c_str());
  return 0;
}

int run_export(const GlobalOptions& global, const ExportOptions& options) {
  (void)global;
  if (options.e57.empty() && options.ply.empty() && options.ifc.empty()) {
    return fail("tlsbim export: nothing to export; give --ifc DIR, --e57 DIR and/or --ply DIR");
  }
  const fs::path dir = options.dir;
  if (!options.ifc.empty()) {
    if (Status st = ensure_directory(options.ifc); !st) return fail(st.error());
    const fs::path out = fs::path(options.ifc) / "model.ifc";
    auto ifc = write_model_ifc(dir, out, options.fmdb);
    if (!ifc) return fail(ifc.error());
    std::printf("tlsbim export: %s\n", out.c_str());
    print_ifc_summary(out, *ifc);
  }
  if (options.e57.empty() && options.ply.empty()) return 0;
  const fs::path session_dir = options.session.empty() ? dir / "session" : fs::path(options.session);
  auto stations = registered_stations(dir / "poses.json");
  if (!stations) return fail(stations.error());
  auto manifest = acq::read_session(session_dir);
  if (!manifest) return fail(manifest.error());
  std::vector<PointCloud> clouds;
  std::vector<std::string> names;
  for (const RegisteredStation& s : *stations) {
    const auto it = std::find_if(manifest->stations.begin(), manifest->stations.end(), [&](const acq::StationRecord& r) { return r.index == s.index; });
    if (it == manifest->stations.end()) return fail((session_dir / "session.json").string() + ": no station " + std::to_string(s.index) + " (poses.json has it)");
    auto cloud = read_pcd(session_dir / it->scan_file);
    if (!cloud) return fail(cloud.error());
    PointCloud finite;
    finite.reserve(cloud->size());
    for (std::size_t i = 0; i < cloud->size(); ++i) {
      if (cloud->points[i].allFinite()) finite.push_back(cloud->points[i], cloud->intensity[i]);
    }
    clouds.push_back(std::move(finite));
    names.push_back("station " + std::to_string(s.index));
  }
  if (!options.e57.empty()) {
    if (Status st = ensure_directory(options.e57); !st) return fail(st.error());
    std::vector<E57WriteScan> scans;
    for (std::size_t k = 0; k < clouds.size(); ++k) scans.push_back({names[k], &clouds[k], (*stations)[k].T_world_scan, nullptr});
    const fs::path out = fs::path(options.e57) / "registered.e57";
    if (Status st = write_e57(out, scans); !st) return fail(st.error());
    std::printf("tlsbim export: %zu scans with their registered poses in %s\n", scans.size(), out.c_str());
  }
  if (!options.ply.empty()) {
    if (Status st = ensure_directory(options.ply); !st) return fail(st.error());
    for (std::size_t k = 0; k < clouds.size(); ++k) {
      char file[32];
      std::snprintf(file, sizeof file, "station_%03d.ply", (*stations)[k].index);
      if (Status st = write_ply(fs::path(options.ply) / file, transformed(clouds[k], (*stations)[k].T_world_scan)); !st) return fail(st.error());
    }
    std::printf("tlsbim export: %zu stations in the world frame as %s/station_NNN.ply\n", clouds.size(), options.ply.c_str());
    if (fs::exists(dir / "registered.pcd")) {
      auto merged = read_pcd(dir / "registered.pcd");
      if (!merged) return fail(merged.error());
      merged->normals.clear();
      if (Status st = write_ply(fs::path(options.ply) / "registered.ply", *merged); !st) return fail(st.error());
      std::printf("tlsbim export: the merged cloud as %s/registered.ply\n", options.ply.c_str());
    }
  }
  return 0;
}

}  // namespace tlsbim::app

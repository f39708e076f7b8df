// tlsbim demo: for now the acquisition scans every planned station directly with the TLS
// simulator (devices arrive with issue 5) and writes DIR/session/ plus DIR/ground_truth/.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/pose_json.hpp"
#include "tlsbim/common/progress.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/evaluation/metrics_file.hpp"
#include "tlsbim/simulators/ground_truth.hpp"
#include "tlsbim/simulators/odometry.hpp"
#include "tlsbim/simulators/scene_loader.hpp"
#include "tlsbim/simulators/scene_mesh.hpp"
#include "tlsbim/simulators/tls_simulator.hpp"

namespace tlsbim::app {
namespace {

namespace fs = std::filesystem;

acq::ScannerProgram program_of(const sim::ScannerModel& s) {
  return {s.horizontal_step_deg, s.vertical_step_deg, s.vertical_fov_min_deg, s.vertical_fov_max_deg, s.max_range};
}

Status write_true_poses(const fs::path& path, const std::string& scene, const std::vector<Pose>& T_world_scan) {
  nlohmann::json stations = nlohmann::json::array();
  for (std::size_t i = 0; i < T_world_scan.size(); ++i) {
    stations.push_back({{"index", i}, {"T_world_scan", pose_to_json(T_world_scan[i])}});
  }
  return write_json(path, {{"format", "tlsbim-poses/1"}, {"scene", scene}, {"source", "ground truth"}, {"stations", stations}});
}

}  // namespace

int run_demo(const GlobalOptions& global, const DemoOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  auto path = sim::find_scene(options.scene);
  if (!path) return fail(path.error());
  auto scene = sim::load_scene(path.value());
  if (!scene) return fail(scene.error());
  const std::uint64_t seed = options.seed.value_or(scene->seed);
  if (options.step_deg) scene->scanner.horizontal_step_deg = scene->scanner.vertical_step_deg = *options.step_deg;
  const fs::path out = options.out.empty() ? fs::path("tlsbim-demo-" + scene->name) : fs::path(options.out);
  const fs::path session_dir = out / "session", truth_dir = out / "ground_truth";

  if (fs::exists(session_dir / "session.json")) {
    if (!options.overwrite) {
      return fail((session_dir / "session.json").string() + " already holds a session; pass --overwrite to replace it or choose another --out");
    }
    std::error_code ec;
    fs::remove_all(session_dir, ec);
    fs::remove_all(truth_dir, ec);
    for (const char* stale : {"registered.pcd", "poses.json", "model.json", "model.obj", "metrics.json"}) fs::remove(out / stale, ec);
    fs::remove_all(out / "error_maps", ec);
    if (ec) return fail(session_dir.string() + ": cannot remove the old session: " + ec.message());
  }

  const TriangleMesh mesh_world = sim::build_scene_mesh(*scene);
  auto simulator = sim::TlsSimulator::create(mesh_world, scene->scanner);
  if (!simulator) return fail(simulator.error());
  const sim::StationPoses poses = sim::plan_station_poses(*scene, seed);
  const Pose T_base_scanner = sim::T_base_scanner(scene->scanner);

  acq::SessionManifest manifest;
  manifest.scene = scene->name;
  manifest.scene_file = fs::absolute(path.value()).string();
  manifest.seed = seed;
  manifest.created_utc = acq::utc_now_iso8601();
  manifest.scanner = program_of(scene->scanner);
  manifest.T_base_scanner = T_base_scanner;
  for (const auto& s : scene->stations) manifest.plan.emplace_back(s.x, s.y, s.yaw_deg.value_or(std::nan("")));
  auto writer = acq::SessionWriter::create(session_dir, manifest);
  if (!writer) return fail(writer.error());

  const std::size_t n = scene->stations.size();
  const std::size_t rays_per_station = simulator.value()->pattern().rays();
  spdlog::info("scene '{}': {} triangles, {} stations, {} rays per station", scene->name, mesh_world.triangle_count(), n,
               rays_per_station);
  ProgressOptions progress_options;
  progress_options.quiet = global.quiet;
  progress_options.unit = "rays";
  ProgressReporter progress("station 1/" + std::to_string(n), rays_per_station * n, progress_options);

  std::vector<Pose> T_world_scan_true;
  std::size_t total_points = 0;
  double scan_seconds = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    progress.set_label("station " + std::to_string(i + 1) + "/" + std::to_string(n));
    const Pose T_world_scan = poses.T_world_base_true[i] * T_base_scanner;
    sim::ScanOptions scan_options;
    scan_options.seed = derive_seed(seed, 0x5CA7, i);
    scan_options.threads = global.threads;
    scan_options.on_rays_done = [&](std::size_t rays) { progress.advance(rays); };
    sim::ScanStats stats;
    const PointCloud cloud_scanner = simulator.value()->scan(T_world_scan, scan_options, &stats);
    acq::StationRecord record;
    record.index = static_cast<int>(i);
    record.T_world_scan_odometry = poses.T_world_base_odometry[i] * T_base_scanner;
    if (Status s = writer->add_station(record, cloud_scanner); !s) return fail(s.error());
    T_world_scan_true.push_back(T_world_scan);
    total_points += cloud_scanner.size();
    scan_seconds += stats.seconds;
    spdlog::debug("station {}: {} points in {:.2f} s", i, cloud_scanner.size(), stats.seconds);
  }
  progress.finish();

  if (Status s = sim::write_ground_truth(truth_dir, *scene); !s) return fail(s.error());
  if (Status s = write_true_poses(truth_dir / "poses.json", scene->name, T_world_scan_true); !s) return fail(s.error());
  if (Status s = write_ply(truth_dir / "scene.ply", mesh_world); !s) return fail(s.error());

  const double acquisition_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (Status s = eval::record_stage_time(out / "metrics.json", "acquisition", acquisition_s); !s) return fail(s.error());

  // Registration (issue 4): the session's scans into registered.pcd and poses.json.
  auto registration = run_registration_stage(global, session_dir, out, truth_dir / "poses.json", 0.0);
  if (!registration) return fail(registration.error());
  // Structure (issue 3) on the registered cloud.
  auto structure = run_model_stage(global, out, path.value().string());
  if (!structure) return fail(structure.error());

  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("tlsbim demo: scene %s, seed %llu, output %s\n", scene->name.c_str(), static_cast<unsigned long long>(seed), out.c_str());
  std::printf("  acquisition   %zu stations, %zu points (%.2f M per station), path %.1f m, ray casting %.1f M rays/s\n", n,
              total_points, static_cast<double>(total_points) / static_cast<double>(n) / 1e6, poses.path_length_m,
              static_cast<double>(rays_per_station * n) / scan_seconds / 1e6);
  std::printf("  session       %s (session.json, %zu scans in scanner frame, odometry priors)\n", session_dir.c_str(), n);
  std::printf("  ground truth  %s (ground_truth.json, poses.json, scene.ply, furniture meshes)\n", truth_dir.c_str());
  const RegistrationSummary& r = registration.value();
  std::printf("  registration  %zu/%zu stations, %zu edges (%zu dropped), %zu points in registered.pcd, %.1f s\n", r.registered,
              r.stations, r.edges, r.dropped_edges, r.cloud_points, r.seconds);
  if (r.evaluated) {
    std::printf("                rotation error max %.4f deg (mean %.4f), translation error max %.2f mm (mean %.2f)\n",
                r.rot_err_deg_max, r.rot_err_deg_mean, r.trans_err_mm_max, r.trans_err_mm_mean);
  }
  print_model_summary(structure.value());
  std::printf("  outputs       model.json, model.obj, metrics.json, error_maps/ in %s\n", out.c_str());
  std::printf("  not yet       openings, furniture, IFC export: later stages of the pipeline\n");
  std::printf("  total         %.1f s\n", total_s);
  return 0;
}

}  // namespace tlsbim::app

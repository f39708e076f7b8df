// tlsbim demo: a real station run against the scene's simulators. The device simulators
// start in this process on loopback and UNIX endpoints (SiteSimulators); the real drivers and
// the session orchestrator scan every planned station through them into DIR/session/; then
// registration and modelling. DIR/ground_truth/ holds the scene's truth and the true poses.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "device_factory.hpp"
#include "station_from_scene.hpp"
#include "tlsbim/fmdb/database.hpp"
#include "scan_localiser.hpp"
#include "tlsbim/acquisition/scan_session.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/pose_json.hpp"
#include "tlsbim/evaluation/metrics_file.hpp"
#include "tlsbim/scene/ground_truth.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/simulators/site_simulators.hpp"

namespace tlsbim::app {
namespace {

namespace fs = std::filesystem;

Status write_true_poses(const fs::path& path, const std::string& scene, const std::map<int, Pose>& T_world_scan) {
  nlohmann::json stations = nlohmann::json::array();
  for (const auto& [index, T] : T_world_scan) stations.push_back({{"index", index}, {"T_world_scan", pose_to_json(T)}});
  return write_json(path, {{"format", "tlsbim-poses/1"}, {"scene", scene}, {"source", "ground truth"}, {"stations", stations}});
}

}  // namespace

int run_demo(const GlobalOptions& global, const DemoOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  auto path = sim::find_scene(options.scene);
  if (!path) return fail(path.error());
  auto scene = sim::load_scene(path.value());
  if (!scene) return fail(scene.error());
  if (options.seed) scene->seed = *options.seed;
  if (Status s = apply_scanner_options(*scene, options.scanner_profile, options.step_deg); !s) return fail(s.error());
  const fs::path out = options.out.empty() ? fs::path("tlsbim-demo-" + scene->name) : fs::path(options.out);
  const fs::path session_dir = out / "session", truth_dir = out / "ground_truth";

  if (fs::exists(session_dir / "session.json")) {
    if (!options.overwrite) {
      return fail((session_dir / "session.json").string() + " already holds a session; pass --overwrite to replace it or choose another --out");
    }
    std::error_code ec;
    fs::remove_all(session_dir, ec);
    fs::remove_all(truth_dir, ec);
    for (const char* stale : {"registered.pcd", "poses.json", "model.json", "model.obj", "model.ifc", "report.html", "metrics.json"}) fs::remove(out / stale, ec);
    fs::remove_all(out / "error_maps", ec);
    if (ec) return fail(session_dir.string() + ": cannot remove the old session: " + ec.message());
  }

  // The simulators, on a bus socket in a short temporary path (AF_UNIX paths are short).
  sim::SiteSimulatorsConfig site_config;
  site_config.dir = fs::temp_directory_path() / ("tlsbim-demo-" + std::to_string(::getpid()));
  site_config.threads = global.threads;
  for (const auto& spec : options.faults) {
    if (Status s = sim::apply_fault_spec(spec, site_config.faults); !s) return fail(s.error());
  }
  // One virtual clock for the simulators, the drivers and the session, the base on a bus in
  // this process: the same seed gives the same session, as fast as the machine computes it.
  const bool wall_clock = options.time_scale.has_value() || site_config.faults.can.any();
  const double time_scale = options.time_scale.value_or(20.0);
  VirtualClock virtual_clock;
  Clock* clock = wall_clock ? nullptr : &virtual_clock;
  site_config.time_scale = time_scale;
  site_config.clock = clock;
  site_config.in_process_bus = !wall_clock;
  std::error_code ec;
  fs::create_directories(site_config.dir, ec);
  if (ec) return fail(site_config.dir.string() + ": cannot create: " + ec.message());
  struct RemoveDir {
    fs::path dir;
    ~RemoveDir() {
      std::error_code e;
      fs::remove_all(dir, e);
    }
  } remove_site_dir{site_config.dir};
  auto site = sim::SiteSimulators::start(*scene, path.value(), site_config);
  if (!site) return fail(site.error());

  acq::StationConfig config;
  config.file = "(demo of " + scene->name + ")";
  config.scene_file = fs::absolute(path.value()).string();
  auto& simulators = *site.value();
  config.robot.can_bus = simulators.can_bus();
  config.robot.time_scale = wall_clock ? time_scale : 1.0;
  config.rfid.serial = site.value()->rfid_pty();
  config.tls.modbus_port = site.value()->tls_modbus_port();
  if (Status s = complete_from_scene(config); !s) return fail(s.error());
  config.seed = scene->seed;
  // The program the station sends the unit: the profile's steps (the file's, or --step).
  config.scanner->horizontal_step_deg = scene->scanner.horizontal_step_deg;
  config.scanner->vertical_step_deg = scene->scanner.vertical_step_deg;

  // The truth a real station never knows: where the base really stood at each station.
  std::map<int, Pose> T_world_scan_true;
  // The head as it really sits on the base (tilted when the profile says so), not as the
  // station's nominal T_base_scanner has it.
  const Pose T_base_scanner = sim::T_base_scanner_true(scene->scanner);
  acq::ScanSessionOptions session_options;
  session_options.quiet = global.quiet;
  session_options.clock = clock;
  ScanLocaliserConfig localiser_config;
  localiser_config.threads = global.threads;
  ScanLocaliser localiser(localiser_config);
  session_options.localise = [&](int station, const PointCloud& cloud, const Pose& prior) { return localiser.place(station, cloud, prior); };
  session_options.on_step = [&](const acq::JournalEntry& e) {
    if (e.step == acq::Step::drive_done) T_world_scan_true[e.station] = site.value()->world().T_world_base() * T_base_scanner;
  };
  spdlog::info("scene '{}': {} stations; simulators on {} (CAN), {} (RFID), Modbus port {}; {}", scene->name, config.plan.size(),
               config.robot.can_bus, config.rfid.serial, config.tls.modbus_port,
               wall_clock ? "wall clock, robot time x" + std::to_string(time_scale) : std::string("virtual clock"));
  DeviceWiring wiring;
  wiring.clock = clock;
  if (!wall_clock) wiring.open_can_bus = [&] { return simulators.robot_bus_node("driver"); };
  const auto devices = make_station_devices(config, wiring);
  auto session = acq::run_scan_session(config, session_dir, *devices, session_options);
  if (!session) return fail(session.error());
  const double acquisition_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::size_t fm_models = 0, fm_items = 0;

  if (Status s = sim::write_ground_truth(truth_dir, *scene); !s) return fail(s.error());
  if (Status s = write_true_poses(truth_dir / "poses.json", scene->name, T_world_scan_true); !s) return fail(s.error());
  if (Status s = write_ply(truth_dir / "scene.ply", site.value()->mesh_world()); !s) return fail(s.error());
  site.value().reset();
  // The site's FM database, as its facility manager would keep it: every tagged item's record
  // and the models' geometry and meshes (docs/fmdb.md).
  const fs::path fm_file = out / "site.fmdb";
  std::error_code fm_ec;
  fs::remove(fm_file, fm_ec);
  {
    auto db = fmdb::Database::open(fm_file, fmdb::OpenMode::create);
    if (!db) return fail(db.error());
    const fmdb::Exchange records = fm_records_of(*scene);
    if (Status s = db->put(records.models, records.items); !s) return fail(s.error());
    fm_models = records.models.size();
    fm_items = records.items.size();
  }
  if (Status s = eval::record_stage_time(out / "metrics.json", "acquisition", acquisition_s); !s) return fail(s.error());
  if (session->done == 0) return fail(session_dir.string() + ": no station was scanned; see the failures above");

  auto registration = run_registration_stage(global, session_dir, out, truth_dir / "poses.json", 0.0);
  if (!registration) return fail(registration.error());
  auto structure = run_model_stage(global, out, path.value().string());
  if (!structure) return fail(structure.error());

  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const acq::ScanSessionSummary& a = session.value();
  std::printf("tlsbim demo: scene %s, seed %llu, output %s\n", scene->name.c_str(), static_cast<unsigned long long>(scene->seed), out.c_str());
  std::printf("  acquisition   %zu/%zu stations through the devices, %zu points (%.2f M per station), %zu tag reads of %zu tags, %.1f s\n",
              a.done, a.stations, a.points, static_cast<double>(a.points) / static_cast<double>(std::max<std::size_t>(a.done, 1)) / 1e6,
              a.tag_reads, a.distinct_tags, acquisition_s);
  std::printf("                driving %.1f s, scanning %.1f s, transfer %.1f s, localising %.1f s; %zu retries, %zu failed\n",
              a.drive_seconds, a.scan_seconds, a.transfer_seconds, a.localise_seconds, a.retries.size(), a.failures.size());
  for (const auto& r : a.retries) std::printf("                retried %s\n", r.c_str());
  for (const auto& f : a.failures) std::printf("                failed  %s\n", f.c_str());
  std::printf("  session       %s (session.json, journal.jsonl, scans/ in scanner frame, tags/)\n", session_dir.c_str());
  std::printf("  ground truth  %s (ground_truth.json, poses.json, scene.ply, furniture meshes)\n", truth_dir.c_str());
  const RegistrationSummary& r = registration.value();
  std::printf("  registration  %zu/%zu stations, %zu edges (%zu dropped), %zu points in registered.pcd, %.1f s\n", r.registered,
              r.stations, r.edges, r.dropped_edges, r.cloud_points, r.seconds);
  if (r.evaluated) {
    std::printf("                rotation error max %.4f deg (mean %.4f), translation error max %.2f mm (mean %.2f)\n",
                r.rot_err_deg_max, r.rot_err_deg_mean, r.trans_err_mm_max, r.trans_err_mm_mean);
  }
  print_model_summary(structure.value());
  std::printf("  FM database   %s: %zu items of %zu models (tlsbim fmdb list %s)\n", (out / "site.fmdb").c_str(), fm_items, fm_models,
              (out / "site.fmdb").c_str());
  std::printf("  outputs       model.ifc, report.html, model.json, model.obj, metrics.json, inventory.json, error_maps/, opening_images/ in %s\n", out.c_str());
  std::printf("  total         %.1f s\n", total_s);
  return 0;
}

}  // namespace tlsbim::app

// tlsbim scan --config C --out SESSION [--resume]: a scanning session through the devices a
// station config names — `tlsbim sim` in another terminal, or the hardware.
#include <cmath>
#include <cstdio>

#include "commands.hpp"
#include "device_factory.hpp"
#include "scan_localiser.hpp"
#include "tlsbim/acquisition/scan_session.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scene_loader.hpp"

namespace tlsbim::app {

Status complete_from_scene(acq::StationConfig& config) {
  if (config.scene_file.empty()) return {};
  auto scene = sim::load_scene(config.scene_file);
  if (!scene) return Error{scene.error().code, config.file.string() + ": scene_file: " + scene.error().message};
  if (config.scene.empty()) config.scene = scene->name;
  if (config.seed == 0) config.seed = scene->seed;
  if (config.plan.empty()) {
    for (const auto& s : scene->stations) config.plan.emplace_back(s.x, s.y, s.yaw_deg.value_or(std::nan("")));
  }
  if (!config.start) config.start = scene->robot.start;
  if (!config.scanner) {
    const auto& m = scene->scanner;
    config.scanner = acq::ScannerProgram{m.horizontal_step_deg, m.vertical_step_deg, m.vertical_fov_min_deg, m.vertical_fov_max_deg, m.max_range};
  }
  if (!config.T_base_scanner) config.T_base_scanner = sim::T_base_scanner(scene->scanner);
  return {};
}

int run_scan(const GlobalOptions& global, const ScanOptions& options) {
  auto config = acq::load_station_config(options.config);
  if (!config) return fail(config.error());
  if (Status s = complete_from_scene(config.value()); !s) return fail(s.error());
  acq::ScanSessionOptions session_options;
  session_options.resume = options.resume;
  session_options.quiet = global.quiet;
  ScanLocaliserConfig localiser_config;
  localiser_config.threads = global.threads;
  ScanLocaliser localiser(localiser_config);
  session_options.localise = [&](int station, const PointCloud& cloud, const Pose& prior) { return localiser.place(station, cloud, prior); };
  const auto devices = make_station_devices(config.value());
  auto summary = acq::run_scan_session(config.value(), options.out, *devices, session_options);
  if (!summary) return fail(summary.error());
  acq::print_summary(stdout, summary.value());
  std::printf("session: %s\n", options.out.c_str());
  return summary->failed == 0 ? 0 : 3;  // 3: the session finished, some stations failed (listed above)
}

}  // namespace tlsbim::app

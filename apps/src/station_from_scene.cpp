#include "station_from_scene.hpp"

#include <cmath>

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

}  // namespace tlsbim::app

#include <cmath>
#include <cstdio>
#include <sstream>

#include "commands.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/scene/building.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/scene/scanner_profiles.hpp"
#include "tlsbim/scene/scene_mesh.hpp"
#include "tlsbim/simulators/tls_simulator.hpp"

namespace tlsbim::app {
namespace {

Result<sim::Scene> load(const std::string& name_or_path) {
  auto path = sim::find_scene(name_or_path);
  if (!path) return std::move(path).error();
  return sim::load_scene(path.value());
}

std::string summary(const sim::Scene& s) {
  std::size_t doors = 0, windows = 0;
  for (const auto& o : s.openings) {
    doors += o.type == sim::OpeningType::door ? 1 : 0;
    windows += o.type == sim::OpeningType::window ? 1 : 0;
  }
  std::ostringstream out;
  out << s.rooms.size() << " rooms, " << sim::derive_walls(s).size() << " walls, " << doors << " doors, " << windows
      << " windows, " << s.columns.size() << " columns, " << s.furniture.size() << " tagged items, "
      << s.stations.size() << " stations";
  return out.str();
}

Result<std::vector<double>> parse_numbers(const std::string& text, const std::string& what) {
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      values.push_back(std::stod(item, &used));
      if (used != item.size() || !std::isfinite(values.back())) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      return make_error(Errc::invalid_argument, what + ": '" + item + "' is not a number");
    }
  }
  return values;
}

}  // namespace

Status apply_scanner_options(sim::Scene& scene, const std::string& profile, std::optional<double> step_deg) {
  if (!profile.empty()) {
    if (Status s = sim::apply_scanner_profile(profile, scene.scanner); !s) return make_error(Errc::invalid_argument, "--scanner-profile: " + s.error().message);
  }
  if (step_deg) scene.scanner.horizontal_step_deg = scene.scanner.vertical_step_deg = *step_deg;
  return {};
}

int fail(const Error& error) { return fail(error.message); }

int fail(const std::string& message) {
  std::fprintf(stderr, "tlsbim: error: %s\n", message.c_str());
  return 1;
}

int run_scenes(const GlobalOptions&) {
  const auto scenes = sim::list_scenes();
  if (scenes.empty()) return fail("no built-in scenes found (searched $TLSBIM_SCENE_PATH and the source tree's scenes/)");
  for (const auto& path : scenes) {
    auto scene = sim::load_scene(path);
    if (!scene) {
      std::printf("%-16s INVALID: %s\n", path.stem().c_str(), scene.error().message.c_str());
      continue;
    }
    std::printf("%-16s %s\n%-16s %s\n", scene->name.c_str(), scene->description.c_str(), "", summary(*scene).c_str());
  }
  return 0;
}

int run_check_scene(const GlobalOptions&, const std::string& file) {
  auto scene = load(file);
  if (!scene) return fail(scene.error());
  std::printf("%s: ok: %s\n", scene->source.c_str(), summary(*scene).c_str());
  return 0;
}

int run_simulate_scan(const GlobalOptions& global, const SimulateScanOptions& options) {
  auto at = parse_numbers(options.at, "--at");
  if (!at) return fail(at.error());
  if (at->size() != 3 && at->size() != 4) return fail("--at: expected x,y,z or x,y,z,yaw_deg, got '" + options.at + "'");
  auto scene = load(options.scene);
  if (!scene) return fail(scene.error());
  if (scene->room_at((*at)[0], (*at)[1]) < 0) {
    spdlog::warn("--at ({}, {}) is outside every room of scene '{}'", (*at)[0], (*at)[1], scene->name);
  }
  if (Status s = apply_scanner_options(*scene, options.scanner_profile, options.step_deg); !s) return fail(s.error());
  auto simulator = sim::TlsSimulator::create(sim::build_scene_mesh(*scene), scene->scanner);
  if (!simulator) return fail(simulator.error());
  // The head stands where --at says, tilted as the scanner profile's mount tilts it.
  Pose T_world_scanner = pose_from_xyz_yaw((*at)[0], (*at)[1], (*at)[2], deg_to_rad(at->size() > 3 ? (*at)[3] : 0.0));
  T_world_scanner.linear() = T_world_scanner.linear() * sim::T_base_scanner_true(scene->scanner).linear();
  sim::ScanOptions scan_options;
  scan_options.seed = options.seed.value_or(scene->seed);
  scan_options.threads = global.threads;
  sim::ScanStats stats;
  const PointCloud cloud_scanner = simulator.value()->scan(T_world_scanner, scan_options, &stats);
  if (cloud_scanner.empty()) return fail("the scan at " + options.at + " returned no points (is the position inside the scene?)");
  if (Status s = write_pcd(options.out, cloud_scanner); !s) return fail(s.error());
  std::printf("%s: %zu points from %zu rays (%zu mixed pixels) in %.2f s\n", options.out.c_str(), stats.returns,
              stats.rays, stats.mixed_pixels, stats.seconds);
  return 0;
}

}  // namespace tlsbim::app

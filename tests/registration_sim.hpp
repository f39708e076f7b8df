// Simulated scanning sessions for the registration tests, in process: the scene is ray-cast
// station by station on demand (a ScanLoader), exactly as `tlsbim demo` scans it (same
// poses, odometry and per-station seeds), so no scan needs to be kept in memory or on disk.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/random.hpp"
#include "tlsbim/registration/register_session.hpp"
#include "tlsbim/simulators/odometry.hpp"
#include "tlsbim/simulators/scene_loader.hpp"
#include "tlsbim/simulators/scene_mesh.hpp"
#include "tlsbim/simulators/tls_simulator.hpp"

namespace tlsbim::test {

struct SimulatedSession {
  sim::Scene scene;
  std::shared_ptr<sim::TlsSimulator> simulator;
  std::uint64_t seed = 0;
  std::vector<Pose> T_world_scan_true;
  std::vector<reg::StationInput> stations;  // with the odometry priors

  // Station k's scan in the scanner frame.
  PointCloud scan(std::size_t k) const {
    sim::ScanOptions options;
    options.seed = derive_seed(seed, 0x5CA7, k);
    return simulator->scan(T_world_scan_true[k], options);
  }
  reg::ScanLoader loader() const {
    return [this](std::size_t k) -> Result<PointCloud> { return scan(k); };
  }
};

// Loads a scene by name or path; step_deg overrides the scanner's angular steps.
inline Result<SimulatedSession> simulate_session(const std::string& scene_name, std::optional<double> step_deg = std::nullopt) {
  auto path = sim::find_scene(scene_name);
  if (!path) return std::move(path).error();
  auto scene = sim::load_scene(*path);
  if (!scene) return std::move(scene).error();
  SimulatedSession s;
  s.scene = std::move(scene.value());
  if (step_deg) s.scene.scanner.horizontal_step_deg = s.scene.scanner.vertical_step_deg = *step_deg;
  s.seed = s.scene.seed;
  auto simulator = sim::TlsSimulator::create(sim::build_scene_mesh(s.scene), s.scene.scanner);
  if (!simulator) return std::move(simulator).error();
  s.simulator = std::move(simulator.value());
  const sim::StationPoses poses = sim::plan_station_poses(s.scene, s.seed);
  const Pose T_base_scanner = sim::T_base_scanner(s.scene.scanner);
  for (std::size_t k = 0; k < poses.T_world_base_true.size(); ++k) {
    s.T_world_scan_true.push_back(poses.T_world_base_true[k] * T_base_scanner);
    s.stations.push_back({static_cast<int>(k), poses.T_world_base_odometry[k] * T_base_scanner, "station " + std::to_string(k)});
  }
  return s;
}

}  // namespace tlsbim::test

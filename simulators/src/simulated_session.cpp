#include "tlsbim/simulators/simulated_session.hpp"

#include "tlsbim/common/random.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scene_mesh.hpp"

namespace tlsbim::sim {

std::optional<Inclination> compensator_reading(const ScannerModel& scanner, const Eigen::Matrix3d& R_world_scan, std::uint64_t seed) {
  Inclination reading = inclination_of(R_world_scan);
  if (rad_to_deg(tilt_angle(reading)) > scanner.inclinometer_range_deg) return std::nullopt;
  Rng rng(derive_seed(seed, 0x1AC11ull));
  const double sigma = deg_to_rad(scanner.inclinometer_sigma_deg);
  reading.x_rad += sigma * rng.normal();
  reading.y_rad += sigma * rng.normal();
  return reading;
}

Result<SessionSimulation> SessionSimulation::create(Scene scene, std::uint64_t seed) {
  SessionSimulation s;
  auto simulator = TlsSimulator::create(build_scene_mesh(scene), scene.scanner);
  if (!simulator) return std::move(simulator).error();
  s.simulator_ = std::move(simulator.value());
  s.seed_ = seed;
  const StationPoses poses = plan_station_poses(scene, seed);
  const Pose T_base_scanner_nominal = T_base_scanner(scene.scanner);
  const Pose T_base_scanner_real = T_base_scanner_true(scene.scanner);
  for (std::size_t k = 0; k < poses.T_world_base_true.size(); ++k) {
    SimulatedStation station;
    station.T_world_scan_true = poses.T_world_base_true[k] * T_base_scanner_real;
    station.T_world_scan_odometry = poses.T_world_base_odometry[k] * T_base_scanner_nominal;
    station.inclination = compensator_reading(scene.scanner, station.T_world_scan_true.linear(), derive_seed(seed, 0x5CA7, k));
    s.stations_.push_back(station);
  }
  s.scene_ = std::move(scene);
  return s;
}

PointCloud SessionSimulation::scan(std::size_t k, int threads) const {
  ScanOptions options;
  options.seed = derive_seed(seed_, 0x5CA7, k);  // as tlsbim demo seeds station k
  options.threads = threads;
  return simulator_->scan(stations_.at(k).T_world_scan_true, options);
}

}  // namespace tlsbim::sim

// A scanning session simulated in process, without the devices: the stations of a scene's
// plan where the robot really stops and where its odometry believes it stops, the head's
// true pose on the base (tilted as the scanner profile says), the compensator's reading, and
// each station's scan ray-cast on demand with the per-station seed `tlsbim demo` derives.
// Tests and benchmarks use it to feed registration and structure without a session directory.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/inclination.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/scene/scene.hpp"
#include "tlsbim/simulators/tls_simulator.hpp"

namespace tlsbim::sim {

struct SimulatedStation {
  Pose T_world_scan_true = Pose::Identity();
  Pose T_world_scan_odometry = Pose::Identity();  // the prior: odometry pose with the nominal T_base_scanner
  std::optional<Inclination> inclination;          // the compensator's reading; none when out of its range
};

class SessionSimulation {
 public:
  // The scene's plan at `seed` (the stops, the odometry and the scans' noise all follow it).
  static Result<SessionSimulation> create(Scene scene, std::uint64_t seed);

  const Scene& scene() const { return scene_; }
  std::uint64_t seed() const { return seed_; }
  std::size_t size() const { return stations_.size(); }
  const SimulatedStation& station(std::size_t k) const { return stations_.at(k); }
  const TlsSimulator& simulator() const { return *simulator_; }

  // Station k's scan in the scanner frame, the same whatever the thread count.
  PointCloud scan(std::size_t k, int threads = 0) const;

 private:
  Scene scene_;
  std::uint64_t seed_ = 0;
  std::shared_ptr<const TlsSimulator> simulator_;
  std::vector<SimulatedStation> stations_;
};

// The compensator's reading of a head at R_world_scan: the true inclination plus its noise
// (ScannerModel::inclinometer_sigma_deg), none beyond its range. `seed` draws the noise.
std::optional<Inclination> compensator_reading(const ScannerModel& scanner, const Eigen::Matrix3d& R_world_scan, std::uint64_t seed);

}  // namespace tlsbim::sim

// Where the robot is and where its odometry believes it is, along a scan plan. The robot
// drives in straight legs from its start to each station; odometry integrates each leg's
// motion with a scale/lateral error (% of distance) and a heading error (deg per metre).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "tlsbim/scene/scene.hpp"

namespace tlsbim::sim {

struct StationPoses {
  std::vector<Eigen::Isometry3d> T_world_base_true;
  std::vector<Eigen::Isometry3d> T_world_base_odometry;
  double path_length_m = 0.0;
};

// The robot's base frame stands on the floor of the station's room, x forward, z up.
// A station without a yaw keeps the heading of the leg that reached it.
StationPoses plan_station_poses(const Scene& scene, std::uint64_t seed);

// The scanner's optical centre on the base: T_base_scanner = translation (0, 0, height).
Eigen::Isometry3d T_base_scanner(const ScannerModel& scanner);

// Where the head really sits: T_base_scanner turned by the mount's tilt (ScannerModel::
// tilt_deg about the horizontal axis at tilt_azimuth_deg of the base frame). The station
// knows only the nominal T_base_scanner; its compensator measures the difference.
Eigen::Isometry3d T_base_scanner_true(const ScannerModel& scanner);

}  // namespace tlsbim::sim

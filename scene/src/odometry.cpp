#include "tlsbim/scene/odometry.hpp"

#include <cmath>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/common/random.hpp"

namespace tlsbim::sim {
namespace {

double floor_at(const Scene& scene, double x, double y) {
  const int r = scene.room_at(x, y);
  return r >= 0 ? scene.rooms[static_cast<std::size_t>(r)].floor : 0.0;
}

}  // namespace

Eigen::Isometry3d T_base_scanner(const ScannerModel& scanner) {
  return pose_from_xyz_yaw(0.0, 0.0, scanner.height, 0.0);
}

Eigen::Isometry3d T_base_scanner_true(const ScannerModel& scanner) {
  const double azimuth = deg_to_rad(scanner.tilt_azimuth_deg);
  const Eigen::Vector3d axis(std::cos(azimuth), std::sin(azimuth), 0.0);
  Eigen::Isometry3d T = T_base_scanner(scanner);
  T.linear() = Eigen::AngleAxisd(deg_to_rad(scanner.tilt_deg), axis).toRotationMatrix();
  return T;
}

StationPoses plan_station_poses(const Scene& scene, std::uint64_t seed) {
  StationPoses out;
  Rng rng(derive_seed(seed, 0x0D0E7E5ull));
  const auto& start = scene.robot.start;
  const Pose T_start = pose_from_xyz_yaw(start.x(), start.y(), floor_at(scene, start.x(), start.y()), deg_to_rad(start.z()));
  Pose T_true_prev = T_start, T_odom_prev = T_start;
  const double sigma_scale = scene.robot.odometry_drift.distance_pct / 100.0;
  const double sigma_yaw_per_m = deg_to_rad(scene.robot.odometry_drift.yaw_deg_per_m);
  for (const Station& s : scene.stations) {
    const Eigen::Vector2d leg = Eigen::Vector2d(s.x, s.y) - T_true_prev.translation().head<2>();
    const double distance = leg.norm();
    const double heading = distance > 1e-6 ? std::atan2(leg.y(), leg.x()) : yaw_of(T_true_prev);
    const double yaw = s.yaw_deg ? deg_to_rad(*s.yaw_deg) : heading;
    const Pose T_true = pose_from_xyz_yaw(s.x, s.y, floor_at(scene, s.x, s.y), yaw);

    // Odometry measures the leg's relative motion with errors that grow with distance.
    const Pose T_prev_true = T_true_prev.inverse() * T_true;
    Pose T_prev_measured = T_prev_true;
    const Eigen::Vector3d dt(sigma_scale * distance * rng.normal(), sigma_scale * distance * rng.normal(), 0.0);
    T_prev_measured.translation() += dt;
    const double yaw_error = sigma_yaw_per_m * distance * rng.normal();
    T_prev_measured.linear() = Eigen::AngleAxisd(yaw_error, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T_prev_measured.linear();
    Pose T_odom = T_odom_prev * T_prev_measured;
    T_odom.translation().z() = T_true.translation().z();  // the base knows the floor it stands on

    out.T_world_base_true.push_back(T_true);
    out.T_world_base_odometry.push_back(T_odom);
    out.path_length_m += distance;
    T_true_prev = T_true;
    T_odom_prev = T_odom;
  }
  return out;
}

}  // namespace tlsbim::sim

#include "tlsbim/common/inclination.hpp"

#include <algorithm>
#include <cmath>

namespace tlsbim {

Eigen::Matrix3d leveling_rotation(const Inclination& r) {
  return (Eigen::AngleAxisd(r.y_rad, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(r.x_rad, Eigen::Vector3d::UnitX())).toRotationMatrix();
}

Inclination inclination_from_up(const Eigen::Vector3d& up) {
  // Rx(x) zeroes the y component of up, then Ry(y) its x component (see the header).
  Inclination r;
  r.x_rad = std::atan2(up.y(), up.z());
  r.y_rad = std::atan2(-up.x(), std::hypot(up.y(), up.z()));
  return r;
}

Inclination inclination_of(const Eigen::Matrix3d& R_world_scan) { return inclination_from_up(R_world_scan.transpose() * Eigen::Vector3d::UnitZ()); }

double tilt_angle(const Inclination& r) {
  const Eigen::Vector3d z_level = leveling_rotation(r) * Eigen::Vector3d::UnitZ();
  return std::acos(std::clamp(z_level.z(), -1.0, 1.0));
}

}  // namespace tlsbim

#include "tlsbim/common/pose.hpp"

#include <algorithm>
#include <cmath>

namespace tlsbim {

Pose pose_from_xyz_yaw(double x, double y, double z, double yaw_rad) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

double yaw_of(const Pose& T) {
  const Eigen::Vector3d x_axis = T.linear().col(0);
  return std::atan2(x_axis.y(), x_axis.x());
}

double rotation_angle_between(const Pose& T_a, const Pose& T_b) {
  const Eigen::Matrix3d R = T_a.linear().transpose() * T_b.linear();
  const double c = std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c);
}

std::array<double, 16> to_row_major(const Pose& T) {
  std::array<double, 16> m{};
  const Eigen::Matrix4d M = T.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[static_cast<std::size_t>(r * 4 + c)] = M(r, c);
  return m;
}

Pose from_row_major(const std::array<double, 16>& m) {
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = m[static_cast<std::size_t>(r * 4 + c)];
  Pose T = Pose::Identity();
  T.linear() = M.block<3, 3>(0, 0);
  T.translation() = M.block<3, 1>(0, 3);
  return T;
}

double wrap_angle(double rad) {
  constexpr double kTwoPi = 6.283185307179586;
  double a = std::fmod(rad + M_PI, kTwoPi);
  if (a <= 0.0) a += kTwoPi;
  return a - M_PI;
}

}  // namespace tlsbim

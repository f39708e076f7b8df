// Poses are Eigen::Isometry3d named for their frames: T_world_scan maps scan coordinates
// into world coordinates. Metres and radians; z up.
#pragma once

#include <Eigen/Geometry>
#include <array>

namespace tlsbim {

using Pose = Eigen::Isometry3d;

// A planar pose: translation (x, y, z) and rotation yaw about +z.
Pose pose_from_xyz_yaw(double x, double y, double z, double yaw_rad);

// Rotation about +z of the pose's x axis projected on the floor plane, in (-pi, pi].
double yaw_of(const Pose& T);

// Angle of the relative rotation between two poses, radians in [0, pi].
double rotation_angle_between(const Pose& T_a, const Pose& T_b);

// Row-major 4x4 matrix, the form poses take in JSON files.
std::array<double, 16> to_row_major(const Pose& T);
Pose from_row_major(const std::array<double, 16>& m);

inline double deg_to_rad(double deg) { return deg * 0.017453292519943295; }
inline double rad_to_deg(double rad) { return rad * 57.29577951308232; }

// Wraps an angle into (-pi, pi].
double wrap_angle(double rad);

}  // namespace tlsbim

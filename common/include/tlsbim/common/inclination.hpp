// A dual-axis compensator's reading (the scanner's inclinometer): how far the head is tilted
// from level, as two angles about the scanner's own x and y axes. The levelling rotation
// R_level_scan = Ry(y_rad) * Rx(x_rad) turns scanner coordinates into the level frame: z
// along gravity (up), heading kept. Registration levels every scan with it (or with the
// floor and ceiling normals where a session has no reading); docs/registration.md.
#pragma once

#include <Eigen/Geometry>

namespace tlsbim {

struct Inclination {
  double x_rad = 0.0;  // about the scanner's x axis (the first rotation of R_level_scan)
  double y_rad = 0.0;  // then about y
};

// The rotation that levels scanner coordinates: R_level_scan * up_scan = (0, 0, 1).
Eigen::Matrix3d leveling_rotation(const Inclination& reading);

// The reading that levels `up_scan` (the world's up in scanner coordinates, any length > 0).
Inclination inclination_from_up(const Eigen::Vector3d& up_scan);

// The reading of a scanner at R_world_scan (z up in the world): what the compensator measures.
Inclination inclination_of(const Eigen::Matrix3d& R_world_scan);

// The tilt from level of a reading: the angle between the scanner's z axis and up, radians.
double tilt_angle(const Inclination& reading);

}  // namespace tlsbim

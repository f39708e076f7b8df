// What every real scan needs before it is registered: non-finite points counted and dropped,
// the minimum-range ring (the scanner's own mount, the platform, the operator) removed, the
// scan levelled, and its noise and point spacing measured. Levelling uses the compensator's
// reading when the session has one, else the normals of the floor and ceiling (every
// horizontal surface of a building is level to well under a degree); a scan tilted more than
// max_tilt_deg is refused with its angle, not forced level. Anything that cannot be checked
// (no reading and no horizontal surfaces) is kept as measured and said in `notes`.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/inclination.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/surface_statistics.hpp"
#include "tlsbim/registration/mixed_pixels.hpp"

namespace tlsbim::reg {

struct ConditioningConfig {
  double min_range_m = 1.0;          // nearer returns are the station's own (mount, platform, operator)
  double max_tilt_deg = 5.0;         // a scan tilted more is refused
  bool level = true;                 // false: keep every scan as measured (a head known to be level)
  // Compensator and floor/ceiling estimate farther apart than this: a note (a sloped floor,
  // or a compensator off its calibration); the compensator is used.
  double max_level_disagreement_deg = 0.5;
  std::size_t min_points = 1000;     // fewer usable points: the scan is refused
  double max_median_range_m = 300.0; // beyond: not metres (millimetres, feet?)
  bool filter_mixed_pixels = true;   // mixed_pixels.hpp
  MixedPixelConfig mixed_pixels;
  SurfaceStatisticsConfig statistics;
};

enum class LevelSource { none, inclinometer, floor_and_ceiling };
const char* to_string(LevelSource source);

struct ConditionedScan {
  PointCloud cloud_level;                              // the usable points, levelled: R_level_scan * p_scan
  // The mixed pixels taken out, levelled: they are not surfaces, but the scanner saw nothing
  // nearer along their rays, which is what its free space is made of (a return wrongly taken
  // for a mixed pixel must not open a hole in it).
  std::vector<Eigen::Vector3f> mixed_level;
  Eigen::Matrix3d R_level_scan = Eigen::Matrix3d::Identity();
  LevelSource level_source = LevelSource::none;
  double tilt_deg = 0.0;                               // the scan's measured tilt from level
  std::optional<double> level_disagreement_deg;        // compensator vs floor and ceiling, when both exist
  std::size_t input_points = 0, non_finite = 0, near_range = 0, mixed_pixels = 0;
  SurfaceStatistics statistics;                        // of the usable points (scanner origin as viewpoint)
  std::vector<std::string> notes;                      // what the operator should know
};

// `name` prefixes every message, e.g. "station 3 (scans/003.pcd)".
Result<ConditionedScan> condition_scan(const PointCloud& cloud_scan, const std::optional<Inclination>& reading,
                                       const ConditioningConfig& config, const std::string& name);

// The up direction of a scan from its horizontal planar patches (floor, ceiling, table tops),
// in the scan's frame; nullopt when none is within max(max_tilt_deg + 3, 30) deg of its z axis
// (wide, so that a tilt beyond max_tilt_deg is measured and refused, not left unlevelled).
// Floor and ceiling are refitted as planes through their patches' centroids.
std::optional<Eigen::Vector3d> up_from_horizontal_surfaces(const std::vector<SurfacePatch>& patches, double max_tilt_deg);

}  // namespace tlsbim::reg

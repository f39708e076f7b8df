// What a cloud measures about itself: the noise across its surfaces and the spacing of its
// points, from planar patches (cubes of patch_size whose points' covariance is flat, on two
// grids half a cube apart, so that a plane lying in one grid's cube face is measured whole
// in the other's). Every
// data-dependent threshold downstream (ICP kernels, voxel sizes, RANSAC tolerances, cell
// supports) is derived from these numbers instead of from the simulator's defaults.
//
// Per patch: sigma = 1.4826 x the median absolute distance to the fitted plane (times
// sqrt(n/(n-3)); robust to mixed pixels behind an edge, unlike sqrt(lambda_min)), the points' area
// from the in-plane spread (a uniform patch of sides a, b has lambda = a^2/12, b^2/12, so
// area = 12 sqrt(lambda_1 lambda_2)) and spacing = sqrt(area / n). With a viewpoint (a scan
// in its scanner frame) the noise is read along the ray (sigma / cos incidence), fitted as
// a + b r, and the spacing as an angle (spacing * sqrt(cos incidence) / r).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace tlsbim {

struct SurfacePatch {
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();  // towards the viewpoint when there is one
  float sigma = 0.0f;    // m, across the surface
  float spacing = 0.0f;  // m, between neighbouring points (of the whole cloud, not the subset)
  std::uint32_t points = 0;
};

struct SurfaceStatisticsConfig {
  double patch_size = 0.30;        // m, cube side
  std::size_t min_points = 12;     // per patch (of the subset)
  double max_flatness = 0.125;     // lambda_min / lambda_mid above this: not a plane
  double min_spread = 0.2;         // lambda_mid / lambda_max below this: a line (an edge, a comet tail), not a plane
  std::size_t max_points = 400000; // a strided subset beyond this (spacing corrected for the stride)
  int threads = 0;                 // the two grids side by side when > 1 (0 = every core)
};

struct SurfaceStatistics {
  std::size_t points = 0;          // finite points measured (before the subset)
  std::size_t planar_patches = 0;  // of both grids (most surfaces are counted twice)
  double noise_m = 0.0;            // median sigma across the planar patches (0 when none)
  double spacing_m = 0.0;          // median spacing on them
  double spacing_p90_m = 0.0;      // the sparse end: 90 % of the patches are denser
  // With a viewpoint:
  double median_range_m = 0.0;     // of the planar patches
  double noise_at_zero_m = 0.0;    // range noise sigma(r) = noise_at_zero_m + noise_per_m * r
  double noise_per_m = 0.0;
  double angular_step_rad = 0.0;   // median angle between neighbouring rays

  bool measured() const { return planar_patches > 0; }
  double range_noise_at(double range_m) const { return noise_at_zero_m + noise_per_m * range_m; }
  double spacing_at(double range_m) const { return angular_step_rad * range_m; }
};

// Measures `points` (non-finite ones are skipped). `viewpoint`: the scanner's origin in the
// points' frame, when they are one scan. `patches`, when given, receives every planar patch.
SurfaceStatistics measure_surfaces(const std::vector<Eigen::Vector3f>& points, const std::optional<Eigen::Vector3f>& viewpoint,
                                   const SurfaceStatisticsConfig& config = {}, std::vector<SurfacePatch>* patches = nullptr);

}  // namespace tlsbim

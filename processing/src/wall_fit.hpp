// Internal: the RANSAC + least-squares fit of one wall plane.
#pragma once

#include <string>
#include <vector>

#include "structure_internal.hpp"

namespace tlsbim::proc::detail {

struct WallFit {
  Eigen::Vector4d plane{1, 0, 0, 0};  // world, unit normal into the room
  std::size_t inliers = 0;
  double delta = 0.0, rms = 0.0;      // mean |distance| and RMS of the inliers
  double sigma = 0.0;                 // noise across the wall (robust)
  double threshold = 0.0;             // max(DIN 18202 tolerance, 3 sigma)
  double along_spread = 0.0;          // standard deviation of the inliers along the wall, m
  bool ok = false;
  std::string why;                    // when not ok
};

// `band`: indices of the points near the candidate line; `length`: the wall's expected width.
WallFit fit_wall(const PointCloud& cloud, const std::vector<std::size_t>& band, const WallCandidate& candidate,
                 double z_floor, double z_ceiling, double length, const StructureConfig& config, const StructureScale& scale,
                 std::uint64_t seed);

bool on_wall(const WallFit& fit, const Eigen::Vector3f& p);

}  // namespace tlsbim::proc::detail

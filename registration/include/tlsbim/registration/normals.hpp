// Surface normals by local PCA (Hoppe et al., "Surface reconstruction from unorganized
// points", 1992): the eigenvector of the smallest eigenvalue of the covariance of a point's
// k nearest neighbours, oriented towards the viewpoint (the scanner's optical centre).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "tlsbim/registration/kdtree.hpp"

namespace tlsbim::reg {

struct NormalConfig {
  int neighbours = 8;            // k of the k-nearest neighbourhood
  float max_radius = 0.0f;       // neighbours farther than this are ignored (0 = no limit) ...
  // ... or than this many times the scan's point spacing at the point's range (its angular
  // step times its distance from the viewpoint), where that is larger: far surfaces of a
  // sparse scan have neighbours farther apart than near ones (0 = no such growth).
  float radius_spacings = 0.0f;
  float angular_step_rad = 0.0f;
  float max_curvature = 0.12f;   // lambda_min / (sum of lambdas) above this: no normal (corners, clutter)
  // A neighbourhood spread along one line (lambda_mid / lambda_max below this) fixes no plane:
  // PCA's smallest axis is then whatever the noise left, not the surface's normal. On a sparse
  // scan that is most of its far floor and walls: a point's nearest neighbours lie on its own
  // scan row (rows of a grazing surface lie farther apart than columns), and the "normal" tilts
  // to the ray, pulling every pair along the corridor (measured: 5-15 mm per 5 m leg at 1 deg
  // steps and 10 mm noise). Such a point is tried again with line_neighbours within line_reach
  // times the radius, which reaches the next rows; a line then (an edge, a pipe, a mixed-pixel
  // comet tail) has no normal.
  float min_spread = 0.1f;
  int line_neighbours = 48;
  float line_reach = 5.0f;
  // A surface seen at more than this angle from its normal has no normal: at grazing incidence
  // ranges are unreliable and mixed-pixel tails, which run along the rays, look like one (0 = no test).
  float max_incidence_deg = 0.0f;
  int threads = 0;               // 0 = all cores
};

// One normal per point of `tree`, facing `viewpoint`; a zero vector where the neighbourhood
// has fewer than 5 points or is not planar enough (ICP skips those points as targets).
std::vector<Eigen::Vector3f> estimate_normals(const KdTree& tree, const Eigen::Vector3f& viewpoint, const NormalConfig& config);

}  // namespace tlsbim::reg

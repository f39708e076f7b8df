// Surface normals by local PCA (Hoppe et al., "Surface reconstruction from unorganized
// points", 1992): the eigenvector of the smallest eigenvalue of the covariance of a point's
// k nearest neighbours, oriented towards the viewpoint (the scanner's optical centre).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "tlsbim/registration/kdtree.hpp"

namespace tlsbim::reg {

struct NormalConfig {
  int neighbours = 12;           // k of the k-nearest neighbourhood
  float max_radius = 0.0f;       // neighbours farther than this are ignored (0 = no limit)
  float max_curvature = 0.12f;   // lambda_min / (sum of lambdas) above this: no normal (corners, clutter)
  int threads = 0;               // 0 = all cores
};

// One normal per point of `tree`, facing `viewpoint`; a zero vector where the neighbourhood
// has fewer than 5 points or is not planar enough (ICP skips those points as targets).
std::vector<Eigen::Vector3f> estimate_normals(const KdTree& tree, const Eigen::Vector3f& viewpoint, const NormalConfig& config);

}  // namespace tlsbim::reg

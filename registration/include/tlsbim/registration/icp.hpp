// Pairwise registration: point-to-plane ICP (Chen & Medioni, "Object modelling by
// registration of multiple range images", 1992), coarse to fine over voxel levels, with a
// Geman-McClure robust kernel as in KISS-ICP (Vizzo et al. 2023), kd-tree correspondences
// searched in parallel, and normals by local PCA on the target.
//
// Parametrisation: a left perturbation in the target frame, T <- Exp(delta) * T with
// delta = [omega; v] (rotation first). IcpResult::information uses that order and frame.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/registration/kdtree.hpp"
#include "tlsbim/registration/normals.hpp"

namespace tlsbim::reg {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct IcpLevel {
  double voxel_size = 0.02;            // m: the level's points are voxel centroids
  double max_correspondence_m = 0.06;  // pairs farther apart are not matched
  double kernel_scale_m = 0.01;        // Geman-McClure scale
  int max_iterations = 30;
  std::size_t max_source_points = 30000;  // strided subset of the source used per iteration
};

struct IcpConfig {
  std::vector<IcpLevel> levels = {  // coarse to fine
      {0.30, 1.00, 0.15, 30, 4000},
      {0.12, 0.40, 0.05, 25, 8000},
      {0.05, 0.15, 0.02, 20, 15000},
      {0.03, 0.06, 0.004, 100, 60000}};  // a kernel near the range noise: mixed pixels and clutter barely pull
  NormalConfig normals;
  double min_normal_cos = 0.5;                // matched normals within 60 deg (walls seen from both sides do not match)
  double converged_rotation_rad = 1e-5;       // an update below both thresholds ends a level
  double converged_translation_m = 1e-5;
  // Or settled: the last six poses within this many times those thresholds of the last one,
  // the updates going back and forth (correspondences that flip on sparse or noisy data keep
  // the update from vanishing; a slide along a corridor is not settled).
  double settled_factor = 100.0;
  double yaw_search_deg = 0.0;                // > 0: coarse hypotheses of +-this about the target's z axis (180: a full turn)
  double yaw_search_step_deg = 5.0;
  // > 0: coarse hypotheses also shifted on a grid of this step over a disc of this radius in
  // the target's xy plane (each with every yaw hypothesis), for a guess whose position may be
  // off by more than the coarsest level's correspondence distance.
  double translation_search_m = 0.0;
  double translation_search_step_m = 1.0;
  // Gate against the guess: a yaw hypothesis, or the result, whose translation moved more than
  // gate_m + gate_rel * |t_guess| from the guess is refused. In a corridor the overlap, and
  // so the consensus, grows by sliding one scan along the other; the prior says it cannot.
  double gate_m = 0.0;                        // 0 and 0: no gate
  double gate_rel = 0.0;
  std::size_t min_inliers = 100;
  // The scans' angular step (0: unknown). Where it is known, a point's neighbourhood for its
  // normal and its correspondence search reach this many times the point spacing at its
  // range, when that is farther than the level's own bounds: far surfaces of a sparse scan.
  double angular_step_rad = 0.0;
  double normal_radius_spacings = 3.0;
  double correspondence_spacings = 0.0;
  int threads = 0;                            // 0 = all cores
};

struct IcpResult {
  Pose T_target_source = Pose::Identity();
  bool converged = false;       // the finest level converged with enough inliers and full rank
  int iterations = 0;           // over all levels
  std::size_t inliers = 0;      // finest level: pairs with |residual| <= 3 kernel scales
  double rmse = 0.0;            // m, point-to-plane, over the inliers
  double overlap = 0.0;         // inliers / source points used at the finest level
  Matrix6d information = Matrix6d::Zero();  // sum J^T J / rmse^2 over the inliers
  double condition = 0.0;       // worse of the rotation and translation blocks: lambda_min / lambda_max
  std::string message;          // why it did not converge; empty otherwise
};

// A scan prepared for ICP: per level its voxel centroids in a kd-tree and their normals.
struct ScanPyramid {
  struct Level {
    double voxel_size = 0.0;
    KdTree tree;
    std::vector<Eigen::Vector3f> normals;
  };
  std::vector<Level> levels;  // as IcpConfig::levels, coarse to fine
  const KdTree& finest() const { return levels.back().tree; }
};

// T with its rotation projected back onto SO(3). Isometry3d::inverse() transposes the
// rotation, so a chain of registrations must keep rotations orthonormal: a scale error of
// 1e-14 would otherwise square at every station along the path.
Pose orthonormalised(const Pose& T);

// Builds the levels of `cloud_scan` (scanner frame: normals face its origin).
Result<ScanPyramid> build_pyramid(const PointCloud& cloud_scan, const IcpConfig& config);

// Aligns source onto target from a guess; runs levels first_level.. of the config. An error
// only for unusable input (empty or mismatched pyramids); a failed alignment comes back
// with converged = false and the reason in message.
Result<IcpResult> align(const ScanPyramid& target, const ScanPyramid& source, const Pose& T_target_source_guess,
                        const IcpConfig& config, std::size_t first_level = 0);

// Convenience: builds both pyramids and aligns.
Result<IcpResult> align_clouds(const PointCloud& target, const PointCloud& source, const Pose& T_target_source_guess,
                               const IcpConfig& config);

}  // namespace tlsbim::reg

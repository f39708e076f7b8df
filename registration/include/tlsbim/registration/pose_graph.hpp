// Global optimisation: a pose graph over every accepted edge, solved with Ceres on the SE(3)
// manifold (retraction T * Exp(delta)) with a robust loss; one node is held fixed as the
// world frame. Edges whose residual contradicts the rest are dropped one at a time, worst
// first, and the graph re-solved (as in the "switchable constraints" spirit of Suenderhauf
// & Protzel 2012, here by an explicit chi-square test).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/registration/icp.hpp"

namespace tlsbim::reg {

struct PoseGraphEdge {
  int from = 0, to = 0;          // node indices
  Pose T_from_to = Pose::Identity();
  Matrix6d information = Matrix6d::Identity();  // [rotation; translation], left perturbation in `from`
};

struct PoseGraphConfig {
  // Covariance added to every edge's ICP covariance: ICP's own information counts each
  // point as independent and is far too confident; the floor bounds it. The values are the
  // systematic errors measured on simulated pairs: mostly rotation (mixed pixels at depth
  // edges and grazing surfaces tilt a pair by up to ~0.005 deg), little translation.
  double floor_rotation_deg = 0.007;
  double floor_translation_m = 0.0002;
  double cauchy_scale = 1.0;       // robust loss on the whitened residual
  bool drop_outliers = true;
  double drop_chi2 = 25.0;         // an edge is a candidate for dropping above this ...
  double drop_min_rotation_deg = 0.05;  // ... and above one of these residuals
  double drop_min_translation_m = 0.005;
  int max_drops = 50;
  int max_hypotheses = 3;          // re-solves from a start along the edges a solution dropped (see optimise_pose_graph)
  int max_iterations = 100;
};

struct EdgeResidual {
  double rotation_deg = 0.0;
  double translation_mm = 0.0;
  double chi2 = 0.0;  // whitened squared residual with the floored information
  bool kept = true;
};

struct PoseGraphResult {
  std::vector<Pose> T_world_node;       // optimised; nodes without edges keep their initial pose
  std::vector<EdgeResidual> residuals;  // one per edge, in input order
  std::vector<bool> connected;          // per node: reached from the anchor through kept edges
  int iterations = 0;                   // Ceres iterations, all solves together
  int solves = 0;
  double initial_cost = 0.0, final_cost = 0.0;
  std::string report;                   // Ceres' brief report of the last solve
};

// The floored information of an edge (see PoseGraphConfig).
Matrix6d floored_information(const Matrix6d& information, const PoseGraphConfig& config);

// Solves the graph; node `anchor` stays at its initial pose. `level_sigma_rad` (per node, may
// be empty; 0: none): the node's frame is levelled by a compensator of this sigma, so its z
// axis is held to the world's (the anchor's, levelled too): ICP's relative roll and pitch
// (a few hundredths of a degree per noisy pair) no longer add up along a chain. Errors for
// bad indices or a failed solve.
Result<PoseGraphResult> optimise_pose_graph(const std::vector<Pose>& initial_T_world_node, const std::vector<PoseGraphEdge>& edges,
                                            int anchor, const PoseGraphConfig& config, const std::vector<double>& level_sigma_rad = {});

// The residual of one edge at the given poses: rotation (deg) and translation (mm) of
// E = (T_world_from^-1 * T_world_to) * T_from_to^-1, the left error in the `from` frame.
EdgeResidual edge_residual(const Pose& T_world_from, const Pose& T_world_to, const PoseGraphEdge& edge, const Matrix6d& information);

}  // namespace tlsbim::reg

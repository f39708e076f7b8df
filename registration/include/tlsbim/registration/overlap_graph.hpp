// Which scans see each other, measured rather than assumed. After ICP: the share of the
// source that found a close target surface, and a visibility (free-space) test in the
// spirit of Huber & Hebert ("Fully automatic registration of multiple 3D data sets", 2003):
// a point of one scan must not lie in space the other scanner saw through. The test counts,
// among the points of one scan that fall where the other scanner measured a surface, those
// in front of that surface (in its free space) against those on it; points behind it are
// occluded and say nothing. Normalised so, a door-sized contradiction is not diluted by the
// rest of the scan. Only points on planar neighbourhoods take part: mixed pixels (the comet
// tails behind depth edges) float in free space by nature.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/registration/icp.hpp"
#include "tlsbim/registration/kdtree.hpp"

namespace tlsbim::reg {

// What a scanner saw: the nearest range per (azimuth, elevation) cell, scanner frame, and the
// nearest over each cell's 3 x 3 neighbourhood. A surface seen at grazing incidence spans a
// wide band of ranges within one cell, and the cell's nearest sample need not lie at its
// near edge: a point counts as in free space only when nearer than the whole neighbourhood.
struct RangeImage {
  double step_rad = 0.0;
  int cols = 0, rows = 0;             // azimuth [-pi, pi), elevation [-pi/2, pi/2]
  std::vector<float> min_range;       // +inf where nothing returned
  std::vector<float> min_range_3x3;
};
RangeImage make_range_image(const std::vector<Eigen::Vector3f>& points_scan, double step_deg = 1.0);

struct FreeSpaceCheck {
  std::size_t checked = 0;     // points that fell on a cell the viewer measured
  std::size_t violations = 0;  // nearer than the viewer's surfaces around its cell by more than the tolerance
  std::size_t consistent = 0;  // on the viewer's surface, within the tolerance
  // Violations among the points the viewer should have seen (violations + consistent), with
  // a prior of 20 consistent points so that a handful of points decides nothing.
  double ratio() const { return static_cast<double>(violations) / (static_cast<double>(violations + consistent) + 20.0); }
};

// The tolerance at range r (of the viewer's surface): tolerance_m + tolerance_rel r + noise_per_m r.
struct FreeSpaceTolerance {
  double at_zero_m = 0.10, rel = 0.02, noise_per_m = 0.0;
  double at(double r) const { return at_zero_m + (rel + noise_per_m) * r; }
};

// Tests `points_other` (other frame; those with a zero normal are skipped when normals are
// given) against the viewer's image, T_view_other mapping them.
FreeSpaceCheck check_free_space(const RangeImage& view, const std::vector<Eigen::Vector3f>& points_other,
                                const std::vector<Eigen::Vector3f>* normals_other, const Pose& T_view_other,
                                const FreeSpaceTolerance& tolerance, std::size_t max_points = 4000);

// Share of the source points (strided subset, those with normals) with a target point within
// `distance` whose normal agrees within acos(min_normal_cos): the overlap ICP would measure.
// The normal test keeps the two faces of a wall seen from its two sides apart.
double predicted_overlap(const KdTree& target, const std::vector<Eigen::Vector3f>& target_normals, const std::vector<Eigen::Vector3f>& source,
                         const std::vector<Eigen::Vector3f>& source_normals, const Pose& T_target_source, double distance,
                         double min_normal_cos, std::size_t max_points = 3000);

struct OverlapConfig {
  double min_overlap = 0.02;                 // measured overlap an edge needs (finest ICP level) ...
  std::size_t min_inliers = 500;             // ... and inliers: a long corridor pair overlaps little but well
  double max_rmse_m = 0.015;                 // point-to-plane RMSE an edge may have
  double max_free_space_violation = 0.10;    // FreeSpaceCheck::ratio() either way
  // An accepted pair above this share is doubtful: kept in the pose graph, but it verifies no
  // station (right pairs measure <= 1 %; a pair slid along a corridor from a wrong pose 6-9 %).
  double doubtful_free_space_violation = 0.03;
  double free_space_tolerance_m = 0.10;      // plus tolerance_rel x range (+ the noise's growth per metre)
  double free_space_tolerance_rel = 0.02;
  double free_space_noise_per_m = 0.0;
  double min_predicted_overlap = 0.10;       // predicted overlap at the current poses to try a loop closure
  double max_pair_distance_m = 35.0;         // stations farther apart are never paired
  double range_image_step_deg = 1.0;
  FreeSpaceTolerance tolerance() const { return {free_space_tolerance_m, free_space_tolerance_rel, free_space_noise_per_m}; }
};

// One edge of the overlap graph: scan `to` (source) registered onto scan `from` (target).
struct OverlapEdge {
  int from = 0, to = 0;
  IcpResult icp;                    // T_target_source = T_from_to
  double free_space_violation = 0.0;
  std::size_t free_space_violations = 0;  // points both ways that lie in the other scan's free space
  std::string method = "icp";       // how the guess was found: icp (prior), wide (odometry search), global (features)
  bool accepted = false;
  std::string reason;               // why it was rejected; empty when accepted
};

// Accepts or rejects an edge from its ICP result and free-space check; sets accepted/reason.
void judge_edge(OverlapEdge& edge, const OverlapConfig& config);

}  // namespace tlsbim::reg

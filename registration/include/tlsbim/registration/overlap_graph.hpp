// Which scans see each other. Overlap is measured, not assumed: after ICP, the share of the
// source that found a close target surface; and a free-space test (visibility consistency,
// as in Huber & Hebert, "Fully automatic registration of multiple 3D data sets", 2003): a
// point of one scan must not lie in space the other scanner saw through. That test rejects
// two rooms laid on top of each other by a shared wall seen from both sides.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/registration/icp.hpp"
#include "tlsbim/registration/kdtree.hpp"

namespace tlsbim::reg {

// What a scanner saw: the nearest range per (azimuth, elevation) cell, scanner frame.
struct RangeImage {
  double step_rad = 0.0;
  int cols = 0, rows = 0;             // azimuth [-pi, pi), elevation [-pi/2, pi/2]
  std::vector<float> min_range;       // +inf where nothing returned
};
RangeImage make_range_image(const std::vector<Eigen::Vector3f>& points_scan, double step_deg = 1.0);

struct FreeSpaceCheck {
  std::size_t checked = 0;     // points that fell on a cell the viewer measured
  std::size_t violations = 0;  // of them, nearer than the viewer's surface by more than the tolerance
  double ratio() const { return checked > 0 ? static_cast<double>(violations) / static_cast<double>(checked) : 0.0; }
};
// Tests `points_other` (other frame) against the viewer's image, T_view_other mapping them.
FreeSpaceCheck check_free_space(const RangeImage& view, const std::vector<Eigen::Vector3f>& points_other, const Pose& T_view_other,
                                double tolerance_m, double tolerance_rel, std::size_t max_points = 4000);

// Share of the source points (strided subset) with a target point within `distance`.
double predicted_overlap(const KdTree& target, const std::vector<Eigen::Vector3f>& source, const Pose& T_target_source,
                         double distance, std::size_t max_points = 3000);

struct OverlapConfig {
  double min_overlap = 0.02;                 // measured overlap an edge needs (finest ICP level) ...
  std::size_t min_inliers = 500;             // ... and inliers: a long corridor pair overlaps little but well
  double max_rmse_m = 0.015;                 // point-to-plane RMSE an edge may have
  double max_free_space_violation = 0.08;    // share of points inside the other's free space
  double free_space_tolerance_m = 0.10;      // plus tolerance_rel x range
  double free_space_tolerance_rel = 0.02;
  double min_predicted_overlap = 0.10;       // coarse overlap at the current poses to try a pair
  double max_pair_distance_m = 35.0;         // stations farther apart are never paired
  double range_image_step_deg = 1.0;
};

// One edge of the overlap graph: scan `to` (source) registered onto scan `from` (target).
struct OverlapEdge {
  int from = 0, to = 0;
  IcpResult icp;                    // T_target_source = T_from_to
  double free_space_violation = 0.0;
  bool accepted = false;
  std::string reason;               // why it was rejected; empty when accepted
};

// Accepts or rejects an edge from its ICP result and free-space check; sets accepted/reason.
void judge_edge(OverlapEdge& edge, const OverlapConfig& config);

}  // namespace tlsbim::reg

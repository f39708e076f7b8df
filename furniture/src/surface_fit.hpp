// Internal: a catalogue model's surface fitted to a room's points — its samples, the ICP in yaw
// and translation (furniture stands upright), and the scores on what the stations could see.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <memory>
#include <optional>
#include <vector>

#include "room_cloud.hpp"
#include "tlsbim/common/mesh.hpp"
#include "tlsbim/registration/kdtree.hpp"

namespace tlsbim::furn::detail {

// ICP: correspondences within this distance, shrinking to the last (the finest reach decides
// whether sparse scan lines need the fit both ways round).
constexpr double kIcpReach[] = {0.08, 0.04, 0.02};

// The model's surface, sampled, with normals (item frame).
struct Samples {
  std::vector<V3> p, n;
  std::shared_ptr<const reg::KdTree> tree;  // of p, in the model's frame
  V3 lo = V3::Zero(), hi = V3::Zero();       // p's bounds: the model's box
};

Samples sample_surface(const TriangleMesh& mesh);

Eigen::Isometry3d pose_xy_yaw(const V2& c, double z, double yaw);

struct Fit {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  double d = 1e9, p = 0.0;
  std::size_t visible = 0;
};


// Point-to-plane ICP of the model's visible samples against the room's points, in yaw and
// translation (furniture stands upright on the floor); the model's normals carry the planes.
// coarse: only the widest stage on a small subset, scored on that subset — to rank the starts
// before the full refinement of the best few. from_coarse: T is a coarse stage's result, whose
// widest reach is not run again.
Fit refine(const Samples& s, const reg::KdTree& tree, const std::vector<V3>& target, const std::vector<V3>& stations,
           Eigen::Isometry3d T, double inlier_m, bool both_ways, bool coarse = false, bool from_coarse = false);

// How far the cloud lies from a model point along its normal: the median normal distance of
// the cloud points within `reach` (the sampling's lateral gap, not an error of the fit), at most
// `cap`; none when no cloud point is that near. The paper's d and P over a cloud sparser than
// its 2.5 cm would otherwise count the gaps between scan lines as misfit.
std::optional<double> support_distance(const reg::KdTree& cloud, const V3& p, const V3& n, double reach, double cap);

// The fit's scores over the surface the stations could see: a sample facing a station counts
// only when nothing of the room (placed items included) stands between them — a chair behind
// a desk shows its upper half, and its hidden legs are no evidence against it. Nor is a sample
// with no cloud point near it where the nearest station that sees it lays its scan lines
// farther apart than the support is looked for (angular step x range): a 3 cm chair rail 4 m
// from a scanner stepping 1 degree falls between two lines as often as not. Those are left out
// only while they are fewer than the samples with support, so a fit in empty space or on
// a few stray points keeps the verdict of its misses.
Fit visible_score(const Samples& s, const Fit& fit, const reg::KdTree& cloud, const reg::KdTree& occluders, const RoomCloud& rc,
                  double inlier_m, double step, double spacing, double angular_step_rad);

}  // namespace tlsbim::furn::detail

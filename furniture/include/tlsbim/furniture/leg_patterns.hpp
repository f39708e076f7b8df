// Chairs by their leg patterns (seed 002, "Modeling of furniture", chairs): in a horizontal
// slice at the legs' height a chair shows a pattern — n discrete leg spots, or a continuous
// star of n arms. Pure functions over 2D points (item frame for the model, world for the cloud).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace tlsbim::furn {

// A compact blob of a slice: its centre and its extent (the larger side of its bounding box).
struct Spot {
  Eigen::Vector2d centre{0, 0};
  double extent = 0.0;
  std::size_t points = 0;
};

// 8-connected blobs of `points` rasterised at `pixel`, no larger than `max_extent`.
std::vector<Spot> find_spots(const std::vector<Eigen::Vector2d>& points, double pixel, double max_extent);

// A pose hypothesis of a pattern: the item frame's origin in the world and its yaw.
struct PatternPose {
  Eigen::Vector2d centre{0, 0};
  double yaw = 0.0;
  int matched = 0;     // leg spots matched (discrete), or 0
  double score = 0.0;  // rms of the matched spots (discrete, m) or 1 - correlation (star)
};

// Discrete patterns: every pair of cloud spots whose distance is one of the model's pairwise
// leg distances (within `tolerance`) proposes the rigid motion mapping that model pair onto it;
// a proposal stands when at least `min_matched` model legs then fall on a cloud spot, and is
// refined by least squares over them (2D Procrustes). Distinct poses (5 cm, 10 degrees apart),
// most legs matched first, then by rms.
std::vector<PatternPose> match_leg_pattern(const std::vector<Eigen::Vector2d>& model_legs, const std::vector<Spot>& cloud_spots,
                                           double tolerance, int min_matched);

// Continuous (star) patterns: the model's slice as an image, turned in `step_deg` steps over one
// period of its n-fold symmetry (360/n degrees), cross-correlated (normalised) with the cloud's
// slice image within `search_radius` of `around`; the best turn and place.
PatternPose match_star_pattern(const std::vector<Eigen::Vector2d>& model_points, const std::vector<Eigen::Vector2d>& cloud_points,
                               const Eigen::Vector2d& around, double search_radius, double pixel, int arms, double step_deg = 2.0);

}  // namespace tlsbim::furn

// Furniture recognition and pose refinement (seed 002, "Modeling of furniture"), in the
// paper's order, each recogniser removing the points it explains: tables (the tabletop's
// slice, compact regions, scatter-matrix directions and lengths), chairs (their leg patterns:
// discrete leg spots by their pairwise distances, a star by cross-correlation; leg_patterns.hpp),
// wardrobe-like furniture (the
// subtraction image of slices below and above its top), baskets (the cross-section in a slice
// from the floor to its height); then ICP of the model's surface against the cloud from every
// pose the model's symmetry allows, the front of a wardrobe by evidence (its back to a wall).
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/furniture/candidates.hpp"
#include "tlsbim/processing/model.hpp"

namespace tlsbim::furn {

struct FurnitureConfig {
  double pixel = 0.0;            // slice images; 0 = clamp(2 s90, 1 cm, 3 cm)
  double size_tolerance = 0.0;   // a region's lengths vs the model's; 0 = max(4 cm, 3 pixels)
  double fit_inlier_m = 0.025;   // P: the share of model points within this of the cloud (the paper's 2.5 cm)
  double angular_step_rad = 0.0; // the scans' angular step (poses.json's data.angular_step_deg); 0 = unknown:
                                 // every visible sample without cloud support counts as a miss
  int threads = 0;
};

struct Placement {
  std::string fm_id, tag, cls, model, room;
  Eigen::Isometry3d T_world_item = Eigen::Isometry3d::Identity();
  double d_cm = 0.0;    // mean distance of the model's visible surface points to the cloud
  double p_pct = 0.0;   // their share within fit_inlier_m
  double score = 0.0;   // the recogniser's criterion: |length error| + |width error|, m
  std::string how;      // which recogniser, which symmetric start won
};

struct FurnitureResult {
  std::vector<Placement> placed;
  std::vector<std::string> not_found;  // FM ids tagged but not found in any room
  std::vector<std::string> notes;
  double seconds = 0.0;
};

// The turn about z after which the model's shape is the same again, radians: 2 pi for a chair
// (its back) or a wardrobe (its doors), pi for a rectangular table or box basket, pi/2 for a
// square one, 0 for a round basket (any turn). An item turned by a multiple of it has not moved.
double shape_yaw_period(const fmdb::ModelRecord& m);

FurnitureResult recognise_furniture(const PointCloud& cloud_world, const proc::BuildingModel& model,
                                    const std::vector<Eigen::Vector3d>& stations_world, const std::vector<Candidate>& candidates,
                                    const FurnitureConfig& config = {});

}  // namespace tlsbim::furn

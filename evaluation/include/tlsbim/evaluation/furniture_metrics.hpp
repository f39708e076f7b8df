// The paper's furniture measures (Table 4, Table 7) against the scene's ground truth, per
// item by FM id: d (mean distance between corresponding surface points of the model at the
// true and the estimated pose), P (their share closer than 2.5 cm), mu (rotation error) and
// t (translation error). A shape that cannot tell poses apart (a rectangular table turned
// 180 deg, a square basket by 90, a round one by any angle) is compared at its nearest
// symmetric pose; chairs (their back) and wardrobes (their front) have none.
#pragma once

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tlsbim/scene/scene.hpp"

namespace tlsbim::eval {

struct PlacedItem {
  std::string fm_id;
  Eigen::Isometry3d T_world_item = Eigen::Isometry3d::Identity();
};

struct FurnitureRow {
  std::string fm_id, cls;
  double d_cm = 0.0, p_pct = 0.0, mu_deg = 0.0, t_cm = 0.0;
};

struct FurnitureMetrics {
  std::size_t gt = 0, found = 0, matched = 0, missed = 0, false_positive = 0;
  std::vector<FurnitureRow> rows;
  std::vector<std::string> missed_ids, false_ids;
  double d_cm_mean = 0.0, p_pct_mean = 0.0, mu_deg_mean = 0.0, t_cm_mean = 0.0;
};

// `placed` in the scene's frame.
FurnitureMetrics evaluate_furniture(const std::vector<PlacedItem>& placed, const sim::Scene& scene);

// metrics.json block "furniture" (DESIGN.md names).
nlohmann::json furniture_block(const FurnitureMetrics& m);

}  // namespace tlsbim::eval

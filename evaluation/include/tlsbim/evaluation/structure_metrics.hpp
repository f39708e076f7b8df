// The paper's structure measures (Table 2, Table 5) against the scene's ground truth: model
// walls matched to ground-truth walls, per wall delta, alpha, d_h, d_w; counts of matched,
// missed and false walls, rooms and columns.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tlsbim/processing/model.hpp"
#include "tlsbim/scene/ground_truth.hpp"
#include "tlsbim/scene/scene.hpp"

namespace tlsbim::eval {

struct WallRow {
  std::string gt, model;  // wall ids
  double delta_cm = 0.0;  // mean distance of the wall's matched points to its plane
  double alpha_deg = 0.0; // horizontal angle between ground-truth and estimated normals
  double dh_cm = 0.0;     // |height difference|
  double dw_cm = 0.0;     // |width difference|
  double offset_cm = 0.0; // distance of the model plane from the true one at the wall's middle
};

struct ColumnRow {
  std::string gt, model;
  double center_cm = 0.0;
  double size_cm = 0.0;  // radius (circle) or mean side (box) difference
};

struct Counts {
  std::size_t gt = 0, found = 0, matched = 0, missed = 0, false_positive = 0;
};

struct StructureMetrics {
  Counts rooms, walls, columns;
  std::vector<WallRow> per_wall;
  std::vector<ColumnRow> per_column;
  std::vector<std::string> missed_walls, false_walls;
  std::vector<std::string> unobserved_walls;  // the outline closed where the data ends: neither found nor false
  double delta_cm_mean = 0.0, alpha_deg_mean = 0.0, dh_cm_mean = 0.0, dw_cm_mean = 0.0;
};

StructureMetrics evaluate_structure(const proc::BuildingModel& model, const sim::Scene& scene);

// metrics.json blocks "rooms", "walls", "columns" (DESIGN.md names).
nlohmann::json rooms_block(const StructureMetrics& m);
nlohmann::json walls_block(const StructureMetrics& m);
nlohmann::json columns_block(const StructureMetrics& m);

}  // namespace tlsbim::eval

// The paper's opening measures (Table 3, Table 6) against the scene's ground truth: each true
// opening matched to the nearest model opening; per opening d_c (centre distance in the
// wall's plane), d_h, d_w; counts of matched, missed and false openings.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tlsbim/processing/model.hpp"
#include "tlsbim/scene/scene.hpp"

namespace tlsbim::eval {

struct OpeningRow {
  std::string gt, model;           // opening ids
  std::string gt_type, type;       // door / window / passage
  std::string gt_state, state;     // doors: open / closed
  double dc_cm = 0.0;              // centre distance along the wall and up (the plane's normal left out:
                                   // an opening found on the far face of a wall is the same opening)
  double dh_cm = 0.0, dw_cm = 0.0; // |height|, |width| differences
};

struct OpeningMetrics {
  std::size_t gt = 0, found = 0, matched = 0, missed = 0, false_positive = 0;
  std::size_t type_wrong = 0, state_wrong = 0;
  std::vector<OpeningRow> rows;
  std::vector<std::string> missed_ids, false_ids;
  double dc_cm_mean = 0.0, dh_cm_mean = 0.0, dw_cm_mean = 0.0;
};

// `model` in the scene's frame. A model opening matches a true one when its centre lies within
// half the true opening's width and height of the true centre, in the true wall's plane.
OpeningMetrics evaluate_openings(const proc::BuildingModel& model, const sim::Scene& scene);

// metrics.json block "openings" (DESIGN.md names, docs/metrics.md).
nlohmann::json openings_block(const OpeningMetrics& m);

}  // namespace tlsbim::eval

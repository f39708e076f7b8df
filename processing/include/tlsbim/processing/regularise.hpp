// Regularisation of the openings (seed 004, "Regularization"): same shape (w, h), same
// alignment (sill and head heights, left edges along a facade) and same spacing (integer
// multiples of the smallest) found by mean-shift clustering with a bandwidth from what the
// data measures; then the layout that moves the openings least (Eq. 6) under those equality
// constraints, added one at a time and dropped when they would push a size outside its
// cluster's +-2 sigma (Jiang et al.'s sequential rule).
#pragma once

#include <string>
#include <vector>

#include "tlsbim/processing/model.hpp"

namespace tlsbim::proc {

struct RegularisationConfig {
  // Mean-shift bandwidth [m]; 0 = from the data: max(1 cm, 4 sigma of the range noise, 3 times
  // the openings' median edge scatter), so that what the edges cannot tell apart is one cluster.
  double bandwidth = 0.0;
  double omega = 0.5;      // Eq. (6): weight of position against shape
};

struct RegularisationReport {
  double bandwidth = 0.0;
  std::vector<std::string> applied, dropped;  // "same shape o1 o2", "sill o3 o7", "spacing o1-o2 = o2-o3", ...
};

// Moves model.openings to the regularised layout (their `constraints` list what held each)
// and re-cuts them into the room B-Reps.
RegularisationReport regularise_openings(BuildingModel& model, const RegularisationConfig& config = {});

}  // namespace tlsbim::proc

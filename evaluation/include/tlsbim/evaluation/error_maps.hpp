// Per-wall error maps like the paper's Fig. 18: every point near a wall plane drawn at its
// (u, v) position on the wall, coloured by its signed distance to the plane.
#pragma once

#include <filesystem>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/processing/model.hpp"
#include "tlsbim/processing/openings.hpp"

namespace tlsbim::eval {

struct ErrorMapOptions {
  double pixel = 0.01;   // m
  double range = 0.02;   // m: colours run from -range (blue) to +range (red)
  double reach = 0.05;   // points farther from the plane are left out
  int threads = 0;       // walls mapped at once; 0 = all cores
};

// Writes DIR/<room>_w<i>.png for every wall, plus DIR/legend.txt. Returns the files written.
Result<std::size_t> write_error_maps(const std::filesystem::path& dir, const proc::BuildingModel& model,
                                     const PointCloud& cloud_world, const ErrorMapOptions& options = {});

// Per-wall opening images like the paper's Fig. 8 and 19: the wall image's labels (occupied
// green, empty white, occluded grey, unseen black; the floor at the bottom) with each opening
// found drawn on it (doors red, windows blue, passages magenta; a molding side thick).
// Writes DIR/<room>_w<i>.png for every wall with an image, plus DIR/legend.txt.
Result<std::size_t> write_opening_images(const std::filesystem::path& dir, const proc::BuildingModel& model,
                                         const std::vector<proc::WallImage>& images);

}  // namespace tlsbim::eval

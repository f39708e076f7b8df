// Internal to the scene loader: the semantic checks that run after parsing.
#pragma once

#include <string>
#include <vector>

#include "tlsbim/scene/floor_obstacles.hpp"
#include "tlsbim/scene/scene.hpp"
#include "tlsbim/scene/scene_loader.hpp"

namespace tlsbim::sim {

// Thrown inside the loader only; parse_scene turns it into an Error value.
struct SceneException {
  SceneErrc code;
  std::string message;
};

// Source lines (0-based) of each element, so that semantic errors point into the file.
struct SceneLines {
  std::vector<int> rooms, openings, columns, furniture, clutter, stations;
  int robot_start = -1;
};

// Clearance the robot base needs around a station.
constexpr double kStationClearance = 0.20;
// The base's centre line through a doorway stays its collision radius from the jambs.
constexpr double kDoorwayClearance = kBaseCollisionRadius;

void validate_scene(const Scene& scene, const SceneLines& lines);

}  // namespace tlsbim::sim

// Internal to the scene loader: the semantic checks that run after parsing.
#pragma once

#include <string>
#include <vector>

#include "tlsbim/simulators/scene.hpp"
#include "tlsbim/simulators/scene_loader.hpp"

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
// The base's centre line through a doorway stays this far from the jambs (half its 0.58 m track
// would leave no 0.8 m door passable: the planner aims for the middle, the jambs are chamfered).
constexpr double kDoorwayClearance = 0.15;

void validate_scene(const Scene& scene, const SceneLines& lines);

}  // namespace tlsbim::sim

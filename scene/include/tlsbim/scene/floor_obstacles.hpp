// What the robot base cannot drive through, in the floor plane: every wall face less the
// floor-level holes of open doors and passages, and the footprints of columns, furniture and
// clutter boxes standing on the floor. The simulated base stops at them (robot_simulator.hpp)
// and check-scene refuses a plan leg that runs into them (scene_validation.cpp).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tlsbim/scene/geometry2d.hpp"
#include "tlsbim/scene/scene.hpp"

namespace tlsbim::sim {

// The simulated base collides as a disc of this radius about its centre. Its 0.58 m track
// would not pass a 0.8 m door off-centre; a station's planner keeps it in the middle, and the
// plan check keeps its centre line this far from the jambs, plus what the odometry drifts.
inline constexpr double kBaseCollisionRadius = 0.15;

struct FloorObstacles {
  struct Wall {
    std::string id;  // the face, "<room>/w<edge>"
    Eigen::Vector2d a{0.0, 0.0}, b{0.0, 0.0};
  };
  struct Solid {
    std::string label;  // "furniture[2] (T1)", "columns[0] (K1)", "clutter[1] (box)"
    Footprint footprint;
  };
  std::vector<Wall> walls;
  std::vector<Solid> solids;
};

// The base can drive through it: a passage, or a door that is open.
bool passable(const Opening& opening);

// `door_clearance`: an open door's hole is narrowed by this at both jambs.
FloorObstacles floor_obstacles(const Scene& scene, double door_clearance = 0.0);

struct Clearance {
  double distance = 0.0;  // from the point to the nearest obstacle; negative inside a footprint
  std::string what;       // the obstacle's id or label; empty when there are none
};
Clearance nearest_obstacle(const FloorObstacles& obstacles, const Eigen::Vector2d& p);

// Distance from p to the footprint's boundary, negative inside.
double signed_distance(const Footprint& f, const Eigen::Vector2d& p);

}  // namespace tlsbim::sim

// What the scene's rooms imply: one wall face per outline edge, with its thickness, the
// faces on its other side, and the holes cut through it (its own openings and those declared
// on the neighbour's face, since an opening goes through the whole wall).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tlsbim/scene/scene.hpp"

namespace tlsbim::sim {

struct WallHole {
  int opening = -1;  // index into Scene::openings
  double u0 = 0.0, u1 = 0.0;  // along the face from its start vertex
  double v0 = 0.0, v1 = 0.0;  // up from the room's floor
};

struct WallFace {
  std::string id;  // "<room>/w<edge>"
  int room = -1;
  int edge = -1;
  Eigen::Vector2d p0{0.0, 0.0}, p1{0.0, 0.0};  // start and end of the interior face
  Eigen::Vector2d direction{1.0, 0.0};          // unit, p0 -> p1
  Eigen::Vector2d inward_normal{0.0, 1.0};      // unit, into the room
  double length = 0.0;
  double floor = 0.0, ceiling = 0.0;
  double thickness = 0.0;
  bool exterior = true;            // no room on the other side
  std::vector<int> neighbours;     // faces of other rooms on the other side of this wall
  std::vector<WallHole> holes;
  bool convex_start = true, convex_end = true;  // the room's corner at p0 / p1 is convex

  // World point of wall coordinates (u along the face, v above the floor, w into the room).
  Eigen::Vector3d at(double u, double v, double w = 0.0) const;
};

// Neighbour faces are parallel, facing each other, overlapping, at most this far apart.
constexpr double kMaxSharedWallThickness = 0.6;

std::vector<WallFace> derive_walls(const Scene& scene);

}  // namespace tlsbim::sim

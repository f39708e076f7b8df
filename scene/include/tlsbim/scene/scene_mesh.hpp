// The scene as triangles: walls with thickness and real holes, reveals, door leaves,
// window frames, moldings, floors, ceilings, columns, clutter, furniture and the outdoors.
#pragma once

#include <cstdint>

#include "tlsbim/common/mesh.hpp"
#include "tlsbim/scene/geometry2d.hpp"
#include "tlsbim/scene/material.hpp"
#include "tlsbim/scene/scene.hpp"

namespace tlsbim::sim {

// Furniture model in its own frame: origin at the footprint centre on the floor, x along
// the model's length, z up.
TriangleMesh make_furniture_mesh(const FurnitureModel& model);

// Plan-view footprint of a furniture model placed at (x, y, yaw): the bounding rectangle,
// or for a star-base chair the circle its arms sweep.
Footprint furniture_footprint(const FurnitureModel& model, double x, double y, double yaw_rad);
double furniture_height(const FurnitureModel& model);

// Every surface of the scene in world coordinates. Glass panes are left out: rays pass.
TriangleMesh build_scene_mesh(const Scene& scene);

}  // namespace tlsbim::sim

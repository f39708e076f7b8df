#include "tlsbim/scene/floor_obstacles.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/scene/building.hpp"
#include "tlsbim/scene/scene_mesh.hpp"

namespace tlsbim::sim {
namespace {

// The base's body reaches this high; a box whose bottom is above it (a shelf) does not stop it.
constexpr double kBaseBodyHeight = 0.40;

}  // namespace

bool passable(const Opening& o) { return o.type == OpeningType::passage || (o.type == OpeningType::door && o.state == DoorState::open); }

double signed_distance(const Footprint& f, const Eigen::Vector2d& p) {
  if (f.kind == Footprint::Kind::circle) return (p - f.center).norm() - f.radius;
  const double c = std::cos(f.yaw_rad), s = std::sin(f.yaw_rad);
  const Eigen::Vector2d d = p - f.center;
  const Eigen::Vector2d q(std::abs(c * d.x() + s * d.y()) - f.half_size.x(), std::abs(-s * d.x() + c * d.y()) - f.half_size.y());
  const Eigen::Vector2d outside = q.cwiseMax(0.0);
  return outside.norm() + std::min(std::max(q.x(), q.y()), 0.0);
}

FloorObstacles floor_obstacles(const Scene& scene, double door_clearance) {
  FloorObstacles out;
  for (const WallFace& w : derive_walls(scene)) {
    std::vector<std::pair<double, double>> gaps;
    for (const WallHole& h : w.holes) {
      if (h.v0 <= 1e-6 && passable(scene.openings[static_cast<std::size_t>(h.opening)]) && h.u1 - h.u0 > 2.0 * door_clearance) {
        gaps.emplace_back(h.u0 + door_clearance, h.u1 - door_clearance);
      }
    }
    std::sort(gaps.begin(), gaps.end());
    double u = 0.0;
    for (const auto& [g0, g1] : gaps) {
      if (g0 > u) out.walls.push_back({w.id, w.p0 + u * w.direction, w.p0 + g0 * w.direction});
      u = std::max(u, g1);
    }
    if (u < w.length) out.walls.push_back({w.id, w.p0 + u * w.direction, w.p1});
  }
  for (std::size_t i = 0; i < scene.columns.size(); ++i) {
    const Column& c = scene.columns[i];
    out.solids.push_back({"columns[" + std::to_string(i) + "] (" + c.id + ")",
                          c.shape == Column::Shape::circle ? Footprint::circle(c.center, c.radius)
                                                           : Footprint::rectangle(c.center, c.size, deg_to_rad(c.yaw_deg))});
  }
  for (std::size_t i = 0; i < scene.furniture.size(); ++i) {
    const FurnitureItem& f = scene.furniture[i];
    const auto model = scene.catalog.find(f.model);
    if (model == scene.catalog.end()) continue;  // the loader has refused such a scene already
    out.solids.push_back({"furniture[" + std::to_string(i) + "] (" + f.fm_id + ")", furniture_footprint(model->second, f.x, f.y, deg_to_rad(f.yaw_deg))});
  }
  for (std::size_t i = 0; i < scene.clutter.size(); ++i) {
    const auto* box = std::get_if<ClutterBox>(&scene.clutter[i]);
    if (box == nullptr) continue;
    const Room* room = scene.find_room(box->room);
    const double bottom = box->center.z() - 0.5 * box->size.z() - (room != nullptr ? room->floor : 0.0);
    if (bottom > kBaseBodyHeight) continue;
    out.solids.push_back({"clutter[" + std::to_string(i) + "] (box)", Footprint::rectangle(box->center.head<2>(), box->size.head<2>(), deg_to_rad(box->yaw_deg))});
  }
  return out;
}

Clearance nearest_obstacle(const FloorObstacles& obstacles, const Eigen::Vector2d& p) {
  Clearance best{std::numeric_limits<double>::infinity(), {}};
  for (const auto& w : obstacles.walls) {
    const double d = distance_to_segment(p, w.a, w.b);
    if (d < best.distance) best = {d, w.id};
  }
  for (const auto& s : obstacles.solids) {
    const double d = signed_distance(s.footprint, p);
    if (d < best.distance) best = {d, s.label};
  }
  return best;
}

}  // namespace tlsbim::sim

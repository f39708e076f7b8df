#include "tlsbim/scene/building.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tlsbim::sim {
namespace {

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Distance from face f's plane to face g behind it, or a negative value when g is not a
// neighbour (not anti-parallel, not behind, too far, or not overlapping along the wall).
double neighbour_distance(const WallFace& f, const WallFace& g) {
  if (f.direction.dot(g.direction) > -0.9999) return -1.0;
  const double d0 = -(g.p0 - f.p0).dot(f.inward_normal);
  const double d1 = -(g.p1 - f.p0).dot(f.inward_normal);
  if (std::abs(d0 - d1) > 1e-6 || d0 <= 1e-6 || d0 > kMaxSharedWallThickness) return -1.0;
  const double a = (g.p0 - f.p0).dot(f.direction), b = (g.p1 - f.p0).dot(f.direction);
  const double overlap = std::min(f.length, std::max(a, b)) - std::max(0.0, std::min(a, b));
  return overlap > 0.01 ? d0 : -1.0;
}

}  // namespace

Eigen::Vector3d WallFace::at(double u, double v, double w) const {
  const Eigen::Vector2d p = p0 + u * direction + w * inward_normal;
  return {p.x(), p.y(), floor + v};
}

std::vector<WallFace> derive_walls(const Scene& scene) {
  std::vector<WallFace> walls;
  for (std::size_t r = 0; r < scene.rooms.size(); ++r) {
    const Room& room = scene.rooms[r];
    const std::size_t n = room.outline.size();
    for (std::size_t e = 0; e < n; ++e) {
      WallFace f;
      f.id = room.id + "/w" + std::to_string(e);
      f.room = static_cast<int>(r);
      f.edge = static_cast<int>(e);
      f.p0 = room.outline[e];
      f.p1 = room.outline[(e + 1) % n];
      f.length = (f.p1 - f.p0).norm();
      f.direction = (f.p1 - f.p0) / f.length;
      f.inward_normal = {-f.direction.y(), f.direction.x()};  // left of a counter-clockwise edge
      f.floor = room.floor;
      f.ceiling = room.ceiling;
      const Eigen::Vector2d prev = room.outline[e] - room.outline[(e + n - 1) % n];
      const Eigen::Vector2d next = room.outline[(e + 2) % n] - room.outline[(e + 1) % n];
      f.convex_start = cross(prev, f.p1 - f.p0) > 0;
      f.convex_end = cross(f.p1 - f.p0, next) > 0;
      walls.push_back(f);
    }
  }
  for (auto& f : walls) {
    double thickness = std::numeric_limits<double>::infinity();
    for (std::size_t g = 0; g < walls.size(); ++g) {
      if (walls[g].room == f.room) continue;
      const double d = neighbour_distance(f, walls[g]);
      if (d > 0) {
        f.neighbours.push_back(static_cast<int>(g));
        thickness = std::min(thickness, d);
      }
    }
    f.exterior = f.neighbours.empty();
    f.thickness = f.exterior ? scene.walls.exterior_thickness : thickness;
  }
  // Holes: each opening on its own face, and through every neighbour face it faces.
  for (std::size_t i = 0; i < scene.openings.size(); ++i) {
    const Opening& o = scene.openings[i];
    const auto own = std::find_if(walls.begin(), walls.end(), [&](const WallFace& w) {
      return scene.rooms[static_cast<std::size_t>(w.room)].id == o.room && w.edge == o.edge;
    });
    if (own == walls.end()) continue;  // validation reports the bad reference
    const double v0 = o.type == OpeningType::window ? o.sill : 0.0;
    own->holes.push_back({static_cast<int>(i), o.offset, o.offset + o.width, v0, v0 + o.height});
    const Eigen::Vector2d a = own->p0 + o.offset * own->direction;
    const Eigen::Vector2d b = own->p0 + (o.offset + o.width) * own->direction;
    for (const int g : own->neighbours) {
      WallFace& other = walls[static_cast<std::size_t>(g)];
      const double ua = (a - other.p0).dot(other.direction), ub = (b - other.p0).dot(other.direction);
      const double u0 = std::max(0.0, std::min(ua, ub)), u1 = std::min(other.length, std::max(ua, ub));
      if (u1 - u0 <= 1e-6) continue;
      const double dv = own->floor - other.floor;
      other.holes.push_back({static_cast<int>(i), u0, u1, v0 + dv, v0 + dv + o.height});
    }
  }
  return walls;
}

}  // namespace tlsbim::sim

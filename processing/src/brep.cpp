// Room B-Rep (paper: "Room boundary B-Rep model", "Final B-Rep model"): the planes are the
// surfaces; consecutive walls, the floor and the ceiling intersect in the vertices; edges
// join them, each bounding two faces; faces are bounded by loops of edges, oriented
// counter-clockwise seen from outside the room's volume. A free column is a through-hole:
// its facets join an inner loop of the floor to an inner loop of the ceiling.
#include "tlsbim/processing/brep.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>

namespace tlsbim::proc {
namespace {

constexpr int kCircleSegments = 32;

class Builder {
 public:
  int vertex(const Eigen::Vector3d& p) {
    brep_.vertices.push_back(p);
    return static_cast<int>(brep_.vertices.size()) - 1;
  }

  int face(BRep::FaceKind kind, const std::string& element, const Eigen::Vector4d& plane) {
    BRep::Face f;
    f.kind = kind;
    f.element = element;
    f.plane = plane / plane.head<3>().norm();
    brep_.faces.push_back(f);
    return static_cast<int>(brep_.faces.size()) - 1;
  }

  // Appends a loop through `vertices` (closed) to face `f`.
  void loop(int f, const std::vector<int>& vertices) {
    std::vector<BRep::EdgeUse> uses;
    for (std::size_t i = 0; i < vertices.size(); ++i) {
      const int a = vertices[i], b = vertices[(i + 1) % vertices.size()];
      const auto key = std::minmax(a, b);
      auto [it, fresh] = edge_of_.emplace(key, static_cast<int>(brep_.edges.size()));
      if (fresh) brep_.edges.push_back({a, b, -1, -1});
      BRep::Edge& e = brep_.edges[static_cast<std::size_t>(it->second)];
      (e.face_a < 0 ? e.face_a : e.face_b) = f;
      uses.push_back({it->second, e.v0 == a});
    }
    brep_.faces[static_cast<std::size_t>(f)].loops.push_back(uses);
  }

  // Appends a loop through `vertices`, turned so that it runs counter-clockwise seen from the
  // side `outward` points to (Newell's normal of the polygon).
  void oriented_loop(int f, std::vector<int> vertices, const Eigen::Vector3d& outward) {
    Eigen::Vector3d newell = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < vertices.size(); ++i) {
      const Eigen::Vector3d& a = vertex_at(vertices[i]);
      const Eigen::Vector3d& c = vertex_at(vertices[(i + 1) % vertices.size()]);
      newell += Eigen::Vector3d((a.y() - c.y()) * (a.z() + c.z()), (a.z() - c.z()) * (a.x() + c.x()), (a.x() - c.x()) * (a.y() + c.y()));
    }
    if (newell.dot(outward) < 0) std::reverse(vertices.begin(), vertices.end());
    loop(f, vertices);
  }

  const Eigen::Vector3d& vertex_at(int v) const { return brep_.vertices[static_cast<std::size_t>(v)]; }

  BRep take() { return std::move(brep_); }

 private:
  BRep brep_;
  std::map<std::pair<int, int>, int> edge_of_;
};

bool intersect3(const Eigen::Vector4d& a, const Eigen::Vector4d& b, const Eigen::Vector4d& c, Eigen::Vector3d& p) {
  Eigen::Matrix3d A;
  A << a.head<3>().transpose(), b.head<3>().transpose(), c.head<3>().transpose();
  if (std::abs(A.determinant()) < 1e-6) return false;
  p = A.partialPivLu().solve(Eigen::Vector3d(-a.w(), -b.w(), -c.w()));
  return p.allFinite();
}

std::vector<Eigen::Vector2d> cross_section(const Column& c) {
  std::vector<Eigen::Vector2d> q;
  if (c.shape == Column::Shape::circle) {
    for (int i = 0; i < kCircleSegments; ++i) {
      const double a = 2.0 * M_PI * i / kCircleSegments;
      q.push_back(c.center + c.radius * Eigen::Vector2d(std::cos(a), std::sin(a)));
    }
  } else {
    const Eigen::Vector2d ax(std::cos(c.yaw), std::sin(c.yaw)), ay(-std::sin(c.yaw), std::cos(c.yaw));
    const Eigen::Vector2d hx = 0.5 * c.size.x() * ax, hy = 0.5 * c.size.y() * ay;
    q = {c.center - hx - hy, c.center + hx - hy, c.center + hx + hy, c.center - hx + hy};
  }
  return q;  // counter-clockwise seen from above
}

// An opening's corners, counter-clockwise in wall coordinates from its bottom left: front[]
// on the wall's face, back[] on its pane `depth` behind.
struct OpeningCorners {
  BRepOpening spec;
  std::array<int, 4> front{}, back{};
  Eigen::Vector2d dir{1, 0};
  Eigen::Vector3d inward{0, 1, 0};
  double z0 = 0.0, z1 = 0.0;
};

Result<OpeningCorners> opening_corners(Builder& b, const Room& room, const Wall& w, const BRepOpening& o) {
  OpeningCorners c;
  c.spec = o;
  const double width = (w.end - w.start).norm();
  c.dir = (w.end - w.start) / width;
  const Eigen::Vector4d face = w.plane / w.plane.head<3>().norm();
  c.inward = face.head<3>();
  const double floor_z = z_on(room.floor_plane, 0.5 * (w.start + w.end));
  c.z0 = floor_z + o.v0;
  c.z1 = floor_z + o.v1;
  const Eigen::Vector4d pane(face.x(), face.y(), face.z(), face.w() + o.depth);  // w = -depth
  const auto jamb = [&](double u) {
    return Eigen::Vector4d(c.dir.x(), c.dir.y(), 0.0, -(c.dir.dot(w.start) + u));
  };
  const Eigen::Vector4d sill = o.reaches_floor ? room.floor_plane : Eigen::Vector4d(0, 0, 1, -c.z0);
  const Eigen::Vector4d head(0, 0, 1, -c.z1);
  const std::array<Eigen::Vector4d, 4> sides = {jamb(o.u0), jamb(o.u1), jamb(o.u1), jamb(o.u0)};
  const std::array<Eigen::Vector4d, 4> levels = {sill, sill, head, head};
  for (int k = 0; k < 4; ++k) {
    Eigen::Vector3d pf, pb;
    if (!intersect3(face, sides[static_cast<std::size_t>(k)], levels[static_cast<std::size_t>(k)], pf) ||
        !intersect3(pane, sides[static_cast<std::size_t>(k)], levels[static_cast<std::size_t>(k)], pb)) {
      return make_error(Errc::invalid_data, room.id + ": opening " + o.element + " has no corners on wall " + w.id);
    }
    c.front[static_cast<std::size_t>(k)] = b.vertex(pf);
    c.back[static_cast<std::size_t>(k)] = b.vertex(pb);
  }
  return c;
}

// The pocket's faces, each counter-clockwise seen from outside the room's volume (which
// takes the pocket in): jambs, head, sill (a door's threshold is floor), pane.
void add_pocket(Builder& b, const Room& room, const Wall& w, const OpeningCorners& c) {
  const auto& F = c.front;
  const auto& B = c.back;
  const Eigen::Vector3d along(c.dir.x(), c.dir.y(), 0.0);
  const auto plane = [](const Eigen::Vector3d& n, const Eigen::Vector3d& through) {
    return Eigen::Vector4d(n.x(), n.y(), n.z(), -n.dot(through));
  };
  const std::string& id = c.spec.element;
  const auto V = [&](int v) { return b.vertex_at(v); };
  const int left = b.face(BRep::FaceKind::opening, id, plane(-along, V(F[0])));
  b.oriented_loop(left, {F[0], F[3], B[3], B[0]}, -along);
  const int right = b.face(BRep::FaceKind::opening, id, plane(along, V(F[1])));
  b.oriented_loop(right, {F[1], B[1], B[2], F[2]}, along);
  const int head = b.face(BRep::FaceKind::opening, id, plane(Eigen::Vector3d::UnitZ(), V(F[2])));
  b.oriented_loop(head, {F[3], F[2], B[2], B[3]}, Eigen::Vector3d::UnitZ());
  const Eigen::Vector4d floor_out = -room.floor_plane / room.floor_plane.head<3>().norm();
  const int sill = c.spec.reaches_floor ? b.face(BRep::FaceKind::floor, room.id + "/floor", floor_out)
                                        : b.face(BRep::FaceKind::opening, id, plane(-Eigen::Vector3d::UnitZ(), V(F[0])));
  b.oriented_loop(sill, {F[0], B[0], B[1], F[1]}, c.spec.reaches_floor ? Eigen::Vector3d(floor_out.head<3>()) : Eigen::Vector3d(-Eigen::Vector3d::UnitZ()));
  const Eigen::Vector4d face = w.plane / w.plane.head<3>().norm();
  const int pane = b.face(BRep::FaceKind::opening, id, -Eigen::Vector4d(face.x(), face.y(), face.z(), face.w() + c.spec.depth));
  b.oriented_loop(pane, {B[0], B[3], B[2], B[1]}, -c.inward);
}

}  // namespace

const char* to_string(BRep::FaceKind kind) {
  switch (kind) {
    case BRep::FaceKind::floor: return "floor";
    case BRep::FaceKind::ceiling: return "ceiling";
    case BRep::FaceKind::wall: return "wall";
    case BRep::FaceKind::column: return "column";
    case BRep::FaceKind::opening: return "opening";
  }
  return "unknown";
}

Result<BRep> build_room_brep(const Room& room, const std::vector<Wall>& walls, const std::vector<Column>& columns,
                             const std::vector<BRepOpening>& openings) {
  const std::size_t n = room.walls.size();
  if (n < 3) return make_error(Errc::invalid_argument, room.id + ": a room B-Rep needs at least 3 walls, got " + std::to_string(n));
  const auto wall = [&](std::size_t j) -> const Wall& { return walls[static_cast<std::size_t>(room.walls[j % n])]; };
  Builder b;
  // Corner j joins wall j and wall j+1; B = on the floor, T = on the ceiling.
  std::vector<int> bottom(n), top(n);
  for (std::size_t j = 0; j < n; ++j) {
    Eigen::Vector3d pb, pt;
    if (!intersect3(wall(j).plane, wall(j + 1).plane, room.floor_plane, pb) ||
        !intersect3(wall(j).plane, wall(j + 1).plane, room.ceiling_plane, pt)) {
      return make_error(Errc::invalid_data, room.id + ": walls " + wall(j).id + " and " + wall(j + 1).id + " do not intersect");
    }
    bottom[j] = b.vertex(pb);
    top[j] = b.vertex(pt);
  }
  // Openings per wall slot, along the wall; their corners from plane intersections.
  std::vector<std::vector<OpeningCorners>> cut(n);
  for (const BRepOpening& o : openings) {
    if (o.wall_slot >= n) return make_error(Errc::invalid_argument, room.id + ": opening " + o.element + " on wall slot " + std::to_string(o.wall_slot) + " of " + std::to_string(n));
    auto corners = opening_corners(b, room, wall(o.wall_slot), o);
    if (!corners) return std::move(corners).error();
    cut[o.wall_slot].push_back(*corners);
  }
  for (auto& list : cut) std::sort(list.begin(), list.end(), [](const OpeningCorners& a, const OpeningCorners& c) { return a.spec.u0 < c.spec.u0; });
  const int floor = b.face(BRep::FaceKind::floor, room.id + "/floor", -room.floor_plane);
  const int ceiling = b.face(BRep::FaceKind::ceiling, room.id + "/ceiling", -room.ceiling_plane);
  // The floor's loop runs corner n-1, n-2, ..., 0: from corner k back along wall k to its
  // start, past the thresholds of wall k's doors.
  std::vector<int> floor_loop, ceiling_loop;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = n - 1 - i;
    floor_loop.push_back(bottom[k]);
    for (auto it = cut[k].rbegin(); it != cut[k].rend(); ++it) {
      if (!it->spec.reaches_floor) continue;
      floor_loop.push_back(it->front[1]);
      floor_loop.push_back(it->front[0]);
    }
    ceiling_loop.push_back(top[i]);
  }
  b.loop(floor, floor_loop);
  b.loop(ceiling, ceiling_loop);
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t s = (j + n - 1) % n;
    const int f = b.face(BRep::FaceKind::wall, wall(j).id, -wall(j).plane);
    std::vector<int> outer = {bottom[s]};
    for (const OpeningCorners& c : cut[j]) {
      if (c.spec.reaches_floor) outer.insert(outer.end(), {c.front[0], c.front[3], c.front[2], c.front[1]});
    }
    outer.insert(outer.end(), {bottom[j], top[j], top[s]});
    b.loop(f, outer);
    for (const OpeningCorners& c : cut[j]) {
      if (!c.spec.reaches_floor) b.oriented_loop(f, {c.front[0], c.front[3], c.front[2], c.front[1]}, c.inward);  // a hole: clockwise from outside
      add_pocket(b, room, wall(j), c);
    }
  }
  for (const Column& c : columns) {
    const auto q = cross_section(c);
    const std::size_t k = q.size();
    std::vector<int> qb(k), qt(k);
    for (std::size_t i = 0; i < k; ++i) {
      qb[i] = b.vertex({q[i].x(), q[i].y(), z_on(room.floor_plane, q[i])});
      qt[i] = b.vertex({q[i].x(), q[i].y(), z_on(room.ceiling_plane, q[i])});
    }
    std::vector<int> floor_hole(qb), ceiling_hole(qt.rbegin(), qt.rend());
    b.loop(floor, floor_hole);
    b.loop(ceiling, ceiling_hole);
    for (std::size_t i = 0; i < k; ++i) {
      const std::size_t next = (i + 1) % k;
      const Eigen::Vector2d d = q[next] - q[i];
      const Eigen::Vector2d towards_axis = Eigen::Vector2d(-d.y(), d.x()).normalized();
      const Eigen::Vector4d plane(towards_axis.x(), towards_axis.y(), 0.0, -towards_axis.dot(q[i]));
      const int f = b.face(BRep::FaceKind::column, c.id, plane);
      b.loop(f, {qb[next], qb[i], qt[i], qt[next]});
    }
  }
  return b.take();
}

TopologyReport check_topology(const BRep& brep, int genus) {
  TopologyReport report;
  report.vertices = static_cast<int>(brep.vertices.size());
  report.edges = static_cast<int>(brep.edges.size());
  report.faces = static_cast<int>(brep.faces.size());
  report.genus = genus;
  std::vector<int> forward(brep.edges.size(), 0), backward(brep.edges.size(), 0);
  report.loops_closed = true;
  for (std::size_t f = 0; f < brep.faces.size(); ++f) {
    const auto& face = brep.faces[f];
    if (face.loops.empty()) report.problems.push_back("face " + std::to_string(f) + " has no loop");
    for (const auto& loop : face.loops) {
      ++report.loops;
      for (std::size_t k = 0; k < loop.size(); ++k) {
        const auto& use = loop[k];
        const auto& next = loop[(k + 1) % loop.size()];
        const BRep::Edge& e = brep.edges[static_cast<std::size_t>(use.edge)];
        const BRep::Edge& en = brep.edges[static_cast<std::size_t>(next.edge)];
        const int end = use.forward ? e.v1 : e.v0;
        const int start_next = next.forward ? en.v0 : en.v1;
        if (end != start_next) report.loops_closed = false;
        (use.forward ? forward : backward)[static_cast<std::size_t>(use.edge)]++;
        if (e.face_a != static_cast<int>(f) && e.face_b != static_cast<int>(f)) {
          report.problems.push_back("edge " + std::to_string(use.edge) + " does not know face " + std::to_string(f));
        }
        // Vertices lie on the face's plane.
        for (const int v : {e.v0, e.v1}) {
          const double d = face.plane.head<3>().dot(brep.vertices[static_cast<std::size_t>(v)]) + face.plane.w();
          if (std::abs(d) > 1e-6) report.problems.push_back("vertex " + std::to_string(v) + " is off the plane of face " + std::to_string(f));
        }
      }
    }
  }
  report.closed = true;
  for (std::size_t e = 0; e < brep.edges.size(); ++e) {
    const auto& edge = brep.edges[e];
    if (forward[e] != 1 || backward[e] != 1 || edge.face_a < 0 || edge.face_b < 0 || edge.face_a == edge.face_b) {
      report.closed = false;
      report.problems.push_back("edge " + std::to_string(e) + " is used " + std::to_string(forward[e]) + "x forward and " +
                                std::to_string(backward[e]) + "x backward");
    }
  }
  report.euler_poincare = report.vertices - report.edges + report.faces - (report.loops - report.faces) - 2 * (report.shells - report.genus);
  return report;
}

}  // namespace tlsbim::proc

// The scene's surfaces as triangles. Walls are built in wall coordinates (u along the
// interior face, v up from the floor, w into the room; w < 0 is inside the wall).
#include "tlsbim/scene/scene_mesh.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/scene/building.hpp"

namespace tlsbim::sim {
namespace {

using V3 = Eigen::Vector3f;

constexpr float kLeafThickness = 0.04f;
constexpr float kFrameWidth = 0.05f, kFrameDepth = 0.06f;

// T_world_wall: x along the face, y into the room, z up; origin at p0 on the floor.
Eigen::Isometry3f wall_frame(const WallFace& f) {
  Eigen::Matrix3f R;
  R.col(0) = V3(static_cast<float>(f.direction.x()), static_cast<float>(f.direction.y()), 0);
  R.col(1) = V3(static_cast<float>(f.inward_normal.x()), static_cast<float>(f.inward_normal.y()), 0);
  R.col(2) = V3::UnitZ();
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = R;
  T.translation() = V3(static_cast<float>(f.p0.x()), static_cast<float>(f.p0.y()), static_cast<float>(f.floor));
  return T;
}

// A box given in wall coordinates: u in [u0,u1], v in [v0,v1], w in [w0,w1].
void add_wall_box(TriangleMesh& mesh, const Eigen::Isometry3f& T_world_wall, double u0, double u1, double v0,
                  double v1, double w0, double w1, Material m) {
  const TriangleMesh b = make_box(V3(static_cast<float>(u0), static_cast<float>(w0), static_cast<float>(v0)),
                                  V3(static_cast<float>(u1), static_cast<float>(w1), static_cast<float>(v1)), id(m));
  mesh.append(b, T_world_wall);
}

// A quad in wall coordinates at depth w, facing +w (into the room) or -w.
void add_wall_quad(TriangleMesh& mesh, const Eigen::Isometry3f& T, double u0, double u1, double v0, double v1, double w,
                   bool facing_room, Material m) {
  const auto p = [&](double u, double v) {
    return T * V3(static_cast<float>(u), static_cast<float>(w), static_cast<float>(v));
  };
  if (facing_room) {
    mesh.add_quad(p(u0, v0), p(u0, v1), p(u1, v1), p(u1, v0), id(m));
  } else {
    mesh.add_quad(p(u0, v0), p(u1, v0), p(u1, v1), p(u0, v1), id(m));
  }
}

// The rectangle [u0,u1] x [0,height] at depth w minus the holes, as a grid of cells.
void add_face_with_holes(TriangleMesh& mesh, const Eigen::Isometry3f& T, double u0, double u1, double height, double w,
                         const std::vector<WallHole>& holes, bool facing_room, Material m) {
  std::vector<double> us{u0, u1}, vs{0.0, height};
  for (const auto& h : holes) {
    us.push_back(std::clamp(h.u0, u0, u1));
    us.push_back(std::clamp(h.u1, u0, u1));
    vs.push_back(std::clamp(h.v0, 0.0, height));
    vs.push_back(std::clamp(h.v1, 0.0, height));
  }
  const auto tidy = [](std::vector<double>& xs) {
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end(), [](double a, double b) { return std::abs(a - b) < 1e-9; }), xs.end());
  };
  tidy(us);
  tidy(vs);
  // Merge cells into vertical strips between consecutive u breaks to keep triangle counts low.
  for (std::size_t i = 0; i + 1 < us.size(); ++i) {
    const double uc = 0.5 * (us[i] + us[i + 1]);
    std::size_t j = 0;
    while (j + 1 < vs.size()) {
      const auto in_hole = [&](std::size_t k) {
        const double vc = 0.5 * (vs[k] + vs[k + 1]);
        return std::any_of(holes.begin(), holes.end(),
                           [&](const WallHole& h) { return uc > h.u0 && uc < h.u1 && vc > h.v0 && vc < h.v1; });
      };
      if (in_hole(j)) {
        ++j;
        continue;
      }
      std::size_t end = j + 1;
      while (end + 1 < vs.size() && !in_hole(end)) ++end;
      add_wall_quad(mesh, T, us[i], us[i + 1], vs[j], vs[end], w, facing_room, m);
      j = end;
    }
  }
}

// Ear clipping of a simple counter-clockwise polygon.
std::vector<std::array<int, 3>> triangulate(const std::vector<Eigen::Vector2d>& poly) {
  std::vector<int> idx(poly.size());
  for (std::size_t i = 0; i < poly.size(); ++i) idx[i] = static_cast<int>(i);
  std::vector<std::array<int, 3>> tris;
  const auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
    return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
  };
  std::size_t guard = 0;
  while (idx.size() > 3 && guard++ < 10000) {
    bool clipped = false;
    for (std::size_t i = 0; i < idx.size(); ++i) {
      const int ia = idx[(i + idx.size() - 1) % idx.size()], ib = idx[i], ic = idx[(i + 1) % idx.size()];
      const auto &a = poly[static_cast<std::size_t>(ia)], &b = poly[static_cast<std::size_t>(ib)], &c = poly[static_cast<std::size_t>(ic)];
      if (cross(a, b, c) <= 1e-12) continue;  // reflex
      bool contains_other = false;
      for (const int k : idx) {
        if (k == ia || k == ib || k == ic) continue;
        const auto& p = poly[static_cast<std::size_t>(k)];
        if (cross(a, b, p) >= 0 && cross(b, c, p) >= 0 && cross(c, a, p) >= 0) {
          contains_other = true;
          break;
        }
      }
      if (contains_other) continue;
      tris.push_back({ia, ib, ic});
      idx.erase(idx.begin() + static_cast<std::ptrdiff_t>(i));
      clipped = true;
      break;
    }
    if (!clipped) break;  // degenerate; validation guarantees simple polygons
  }
  if (idx.size() == 3) tris.push_back({idx[0], idx[1], idx[2]});
  return tris;
}

void add_slab(TriangleMesh& mesh, const Room& room, double z, bool facing_up, Material m) {
  const auto at = [&](int i) {
    const auto& p = room.outline[static_cast<std::size_t>(i)];
    return V3(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(z));
  };
  for (const auto& t : triangulate(room.outline)) {
    if (facing_up) {
      mesh.add_triangle(at(t[0]), at(t[1]), at(t[2]), id(m));
    } else {
      mesh.add_triangle(at(t[0]), at(t[2]), at(t[1]), id(m));
    }
  }
}

class SceneMeshBuilder {
 public:
  explicit SceneMeshBuilder(const Scene& scene) : s_(scene), walls_(derive_walls(scene)) {}

  TriangleMesh build() {
    for (const Room& room : s_.rooms) {
      add_slab(mesh_, room, room.floor, true, Material::floor);
      add_slab(mesh_, room, room.ceiling, false, Material::ceiling);
    }
    for (const WallFace& f : walls_) add_wall(f);
    for (const WallFace& f : walls_) {
      for (const WallHole& h : f.holes) {
        if (owns(f, h)) add_opening(f, h);
      }
    }
    add_columns();
    add_clutter();
    add_furniture();
    add_outdoor();
    return std::move(mesh_);
  }

 private:
  bool owns(const WallFace& f, const WallHole& h) const {
    const Opening& o = s_.openings[static_cast<std::size_t>(h.opening)];
    return s_.rooms[static_cast<std::size_t>(f.room)].id == o.room && f.edge == o.edge;
  }

  void add_wall(const WallFace& f) {
    const Eigen::Isometry3f T = wall_frame(f);
    const double height = f.ceiling - f.floor;
    add_face_with_holes(mesh_, T, 0.0, f.length, height, 0.0, f.holes, true, Material::plaster);
    if (!f.exterior) return;  // the far face is the neighbour room's interior face
    // Exterior face, extended over the corner square at convex corners.
    const double t = f.thickness;
    const double u_start = f.convex_start ? -t : 0.0, u_end = f.length + (f.convex_end ? t : 0.0);
    add_face_with_holes(mesh_, T, u_start, u_end, height, -t, f.holes, false, Material::plaster);
  }

  // Reveals, thresholds, leaves, frames and moldings of the opening that face `f` owns.
  void add_opening(const WallFace& f, const WallHole& h) {
    const Opening& o = s_.openings[static_cast<std::size_t>(h.opening)];
    const Eigen::Isometry3f T = wall_frame(f);
    const double t = f.thickness;
    // Reveals: the hole's sides through the wall.
    const auto p = [&](double u, double v, double w) {
      return T * V3(static_cast<float>(u), static_cast<float>(w), static_cast<float>(v));
    };
    const auto m = id(Material::plaster);
    mesh_.add_quad(p(h.u0, h.v0, 0), p(h.u0, h.v0, -t), p(h.u0, h.v1, -t), p(h.u0, h.v1, 0), m);  // left jamb
    mesh_.add_quad(p(h.u1, h.v0, 0), p(h.u1, h.v1, 0), p(h.u1, h.v1, -t), p(h.u1, h.v0, -t), m);  // right jamb
    mesh_.add_quad(p(h.u0, h.v1, 0), p(h.u0, h.v1, -t), p(h.u1, h.v1, -t), p(h.u1, h.v1, 0), m);  // head
    const auto floor_m = id(h.v0 > 1e-9 ? Material::plaster : Material::floor);
    mesh_.add_quad(p(h.u0, h.v0, 0), p(h.u1, h.v0, 0), p(h.u1, h.v0, -t), p(h.u0, h.v0, -t), floor_m);  // sill / threshold

    if (o.type == OpeningType::door) add_leaf(T, h, o, t);
    if (o.type == OpeningType::window) add_window_frame(T, h, o);
    if (o.molding) {
      add_molding(T, h, o, 0.0, +1.0);
      if (o.molding->both_sides) {
        if (f.exterior) {
          add_molding(T, h, o, -t, -1.0);
        } else {
          for (const int g : f.neighbours) {
            const WallFace& other = walls_[static_cast<std::size_t>(g)];
            for (const WallHole& k : other.holes) {
              if (k.opening == h.opening) add_molding(wall_frame(other), k, o, 0.0, +1.0);
            }
          }
        }
      }
    }
  }

  void add_leaf(const Eigen::Isometry3f& T, const WallHole& h, const Opening& o, double t) {
    const double width = h.u1 - h.u0 - 0.01, height = h.v1 - h.v0 - 0.01;
    if (o.state == DoorState::closed) {
      const double w_front = -std::min(0.02, 0.25 * t);
      add_wall_box(mesh_, T, h.u0 + 0.005, h.u1 - 0.005, h.v0 + 0.005, h.v1 - 0.005, w_front - kLeafThickness, w_front,
                   Material::paint);
      return;
    }
    // Hinged at the opening's start side, swung into the room by leaf_angle.
    const TriangleMesh leaf = make_box(V3(0.005f, -kLeafThickness, 0.005f),
                                       V3(static_cast<float>(width), 0.0f, static_cast<float>(height)), id(Material::paint));
    // The wall frame's axes are (u, w, v): a positive turn about its z (up) swings u towards w.
    Eigen::Isometry3f T_wall_leaf = Eigen::Isometry3f::Identity();
    T_wall_leaf.translation() = V3(static_cast<float>(h.u0), 0.0f, static_cast<float>(h.v0));
    T_wall_leaf.linear() = Eigen::AngleAxisf(static_cast<float>(deg_to_rad(o.leaf_angle_deg)), V3::UnitZ()).toRotationMatrix();
    mesh_.append(leaf, T * T_wall_leaf);
  }

  void add_window_frame(const Eigen::Isometry3f& T, const WallHole& h, const Opening& o) {
    const double w1 = -o.recess, w0 = w1 - kFrameDepth;
    const double fw = kFrameWidth;
    add_wall_box(mesh_, T, h.u0, h.u1, h.v0, h.v0 + fw, w0, w1, Material::frame);
    add_wall_box(mesh_, T, h.u0, h.u1, h.v1 - fw, h.v1, w0, w1, Material::frame);
    add_wall_box(mesh_, T, h.u0, h.u0 + fw, h.v0 + fw, h.v1 - fw, w0, w1, Material::frame);
    add_wall_box(mesh_, T, h.u1 - fw, h.u1, h.v0 + fw, h.v1 - fw, w0, w1, Material::frame);
    if (!o.glass) add_wall_quad(mesh_, T, h.u0 + fw, h.u1 - fw, h.v0 + fw, h.v1 - fw, 0.5 * (w0 + w1), true, Material::opaque_glass);
  }

  // Molding strips around the hole on the face at depth w_face, protruding towards `side`.
  void add_molding(const Eigen::Isometry3f& T, const WallHole& h, const Opening& o, double w_face, double side) {
    const double mw = o.molding->width, md = o.molding->depth;
    const double wa = w_face, wb = w_face + side * md;
    const double w0 = std::min(wa, wb), w1 = std::max(wa, wb);
    const bool has_bottom = h.v0 > 1e-9;
    const double v_bottom = has_bottom ? h.v0 - mw : h.v0;
    add_wall_box(mesh_, T, h.u0 - mw, h.u0, v_bottom, h.v1 + mw, w0, w1, Material::paint);
    add_wall_box(mesh_, T, h.u1, h.u1 + mw, v_bottom, h.v1 + mw, w0, w1, Material::paint);
    add_wall_box(mesh_, T, h.u0, h.u1, h.v1, h.v1 + mw, w0, w1, Material::paint);
    if (has_bottom) add_wall_box(mesh_, T, h.u0, h.u1, h.v0 - mw, h.v0, w0, w1, Material::paint);
  }

  void add_columns() {
    for (const Column& c : s_.columns) {
      const int r = s_.room_at(c.center.x(), c.center.y());
      const Room& room = s_.rooms[static_cast<std::size_t>(std::max(r, 0))];
      const auto z0 = static_cast<float>(room.floor), z1 = static_cast<float>(room.ceiling);
      if (c.shape == Column::Shape::circle) {
        mesh_.append(make_cylinder(static_cast<float>(c.center.x()), static_cast<float>(c.center.y()),
                                   static_cast<float>(c.radius), z0, z1, 64, id(Material::plaster), false, false));
      } else {
        const V3 half(static_cast<float>(c.size.x() / 2), static_cast<float>(c.size.y() / 2), 0);
        const TriangleMesh b = make_box(V3(-half.x(), -half.y(), z0), V3(half.x(), half.y(), z1), id(Material::plaster));
        Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
        T.linear() = Eigen::AngleAxisf(static_cast<float>(deg_to_rad(c.yaw_deg)), V3::UnitZ()).toRotationMatrix();
        T.translation() = V3(static_cast<float>(c.center.x()), static_cast<float>(c.center.y()), 0);
        mesh_.append(b, T);
      }
    }
  }

  const WallFace* face_of(const std::string& room, int edge) const {
    for (const auto& f : walls_) {
      if (s_.rooms[static_cast<std::size_t>(f.room)].id == room && f.edge == edge) return &f;
    }
    return nullptr;
  }

  void add_clutter() {
    for (const Clutter& c : s_.clutter) {
      if (const auto* b = std::get_if<ClutterBox>(&c)) {
        const V3 half = (0.5 * b->size).cast<float>();
        Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
        T.linear() = Eigen::AngleAxisf(static_cast<float>(deg_to_rad(b->yaw_deg)), V3::UnitZ()).toRotationMatrix();
        T.translation() = b->center.cast<float>();
        mesh_.append(make_box(-half, half, id(Material::fabric)), T);
      } else if (const auto* p = std::get_if<Picture>(&c)) {
        if (const WallFace* f = face_of(p->room, p->edge)) {
          add_wall_box(mesh_, wall_frame(*f), p->offset, p->offset + p->width, p->bottom, p->bottom + p->height, 0.0,
                       p->depth, Material::picture);
        }
      } else if (const auto* k = std::get_if<Skirting>(&c)) {
        add_skirting(*k);
      } else if (const auto* cu = std::get_if<Curtain>(&c)) {
        add_curtain(*cu);
      }
    }
  }

  void add_skirting(const Skirting& k) {
    for (const WallFace& f : walls_) {
      const std::string& room = s_.rooms[static_cast<std::size_t>(f.room)].id;
      if (!k.rooms.empty() && std::find(k.rooms.begin(), k.rooms.end(), room) == k.rooms.end()) continue;
      // Runs along the face, broken where a hole reaches the floor.
      std::vector<std::pair<double, double>> gaps;
      for (const auto& h : f.holes) {
        if (h.v0 < k.height) gaps.emplace_back(h.u0, h.u1);
      }
      std::sort(gaps.begin(), gaps.end());
      double u = 0.0;
      const Eigen::Isometry3f T = wall_frame(f);
      for (const auto& [g0, g1] : gaps) {
        if (g0 > u) add_wall_box(mesh_, T, u, g0, 0.0, k.height, 0.0, k.depth, Material::paint);
        u = std::max(u, g1);
      }
      if (u < f.length) add_wall_box(mesh_, T, u, f.length, 0.0, k.height, 0.0, k.depth, Material::paint);
    }
  }

  // A pleated curtain in front of the opening, drawn from its start side over `cover` of its width.
  void add_curtain(const Curtain& c) {
    const Opening* o = s_.find_opening(c.opening);
    const WallFace* f = o != nullptr ? face_of(o->room, o->edge) : nullptr;
    if (f == nullptr) return;
    const Eigen::Isometry3f T = wall_frame(*f);
    const double mw = o->molding ? o->molding->width : 0.0, md = o->molding ? o->molding->depth : 0.0;
    const double u0 = o->offset - mw - 0.05, u1 = o->offset + c.cover * o->width;
    const double v_low = o->type == OpeningType::window ? std::max(0.02, o->sill - 0.15) : 0.02;
    const double v_high = std::min(f->ceiling - f->floor - 0.02, (o->type == OpeningType::window ? o->sill : 0.0) + o->height + 0.25);
    const double w_mid = md + 0.08, amplitude = 0.03, pleat = 0.06;
    const int steps = std::max(2, static_cast<int>(std::ceil((u1 - u0) / pleat)));
    for (int i = 0; i < steps; ++i) {
      const double ua = u0 + (u1 - u0) * i / steps, ub = u0 + (u1 - u0) * (i + 1) / steps;
      const double wa = w_mid + ((i % 2) ? amplitude : -amplitude), wb = w_mid + ((i % 2) ? -amplitude : amplitude);
      const auto p = [&](double u, double v, double w) {
        return T * V3(static_cast<float>(u), static_cast<float>(w), static_cast<float>(v));
      };
      mesh_.add_quad(p(ua, v_low, wa), p(ub, v_low, wb), p(ub, v_high, wb), p(ua, v_high, wa), id(Material::fabric));
    }
  }

  void add_furniture() {
    for (const FurnitureItem& item : s_.furniture) {
      const auto model = s_.catalog.find(item.model);
      const Room* room = s_.find_room(item.room);
      if (model == s_.catalog.end() || room == nullptr) continue;
      Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
      T.linear() = Eigen::AngleAxisf(static_cast<float>(deg_to_rad(item.yaw_deg)), V3::UnitZ()).toRotationMatrix();
      T.translation() = V3(static_cast<float>(item.x), static_cast<float>(item.y), static_cast<float>(room->floor));
      mesh_.append(make_furniture_mesh(model->second), T);
    }
  }

  void add_outdoor() {
    if (s_.outdoor.ground) {
      Eigen::AlignedBox2d extent;
      for (const Room& r : s_.rooms) {
        for (const auto& p : r.outline) extent.extend(p);
      }
      const double reach = s_.scanner.max_range + 5.0;
      const auto z = static_cast<float>(*s_.outdoor.ground);
      const auto x0 = static_cast<float>(extent.min().x() - reach), x1 = static_cast<float>(extent.max().x() + reach);
      const auto y0 = static_cast<float>(extent.min().y() - reach), y1 = static_cast<float>(extent.max().y() + reach);
      mesh_.add_quad(V3(x0, y0, z), V3(x1, y0, z), V3(x1, y1, z), V3(x0, y1, z), id(Material::outdoor));
    }
    const double base = s_.outdoor.ground.value_or(0.0);
    for (const Facade& f : s_.outdoor.facades) {
      const V3 a(static_cast<float>(f.from.x()), static_cast<float>(f.from.y()), static_cast<float>(base));
      const V3 b(static_cast<float>(f.to.x()), static_cast<float>(f.to.y()), static_cast<float>(base));
      const V3 up(0, 0, static_cast<float>(f.height));
      mesh_.add_quad(a, b, b + up, a + up, id(Material::outdoor));
    }
  }

  const Scene& s_;
  std::vector<WallFace> walls_;
  TriangleMesh mesh_;
};

}  // namespace

float reflectivity(Material m) {
  switch (m) {
    case Material::plaster: return 0.78f;
    case Material::floor: return 0.45f;
    case Material::ceiling: return 0.85f;
    case Material::paint: return 0.70f;
    case Material::wood: return 0.50f;
    case Material::metal: return 0.62f;
    case Material::fabric: return 0.35f;
    case Material::plastic: return 0.55f;
    case Material::frame: return 0.60f;
    case Material::picture: return 0.40f;
    case Material::outdoor: return 0.30f;
    case Material::opaque_glass: return 0.25f;
    case Material::count: break;
  }
  return 0.5f;
}

TriangleMesh build_scene_mesh(const Scene& scene) { return SceneMeshBuilder(scene).build(); }

}  // namespace tlsbim::sim

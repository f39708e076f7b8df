#include "tlsbim/processing/model_io.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "tlsbim/common/file_io.hpp"

namespace tlsbim::proc {
namespace {

using nlohmann::json;

json vec(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }
json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json vec(const Eigen::Vector4d& v) { return json::array({v.x(), v.y(), v.z(), v.w()}); }

json brep_json(const BRep& b) {
  json vertices = json::array(), edges = json::array(), faces = json::array();
  for (const auto& v : b.vertices) vertices.push_back(vec(v));
  for (const auto& e : b.edges) edges.push_back({{"vertices", {e.v0, e.v1}}, {"faces", {e.face_a, e.face_b}}});
  for (const auto& f : b.faces) {
    json loops = json::array();
    for (const auto& loop : f.loops) {
      json uses = json::array();
      // An edge use is the edge index, negated (-(e+1)) when traversed from v1 to v0.
      for (const auto& u : loop) uses.push_back(u.forward ? u.edge : -(u.edge + 1));
      loops.push_back(uses);
    }
    faces.push_back({{"kind", to_string(f.kind)}, {"element", f.element}, {"plane", vec(f.plane)}, {"loops", loops}});
  }
  return {{"vertices", vertices}, {"edges", edges}, {"faces", faces}};
}

std::vector<Eigen::Vector3d> loop_points(const BRep& b, const std::vector<BRep::EdgeUse>& loop) {
  std::vector<Eigen::Vector3d> poly;
  for (const auto& u : loop) {
    const auto& e = b.edges[static_cast<std::size_t>(u.edge)];
    poly.push_back(b.vertices[static_cast<std::size_t>(u.forward ? e.v0 : e.v1)]);
  }
  return poly;
}

// Segments ab and cd cross (touching at an end does not count).
bool segments_cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, const Eigen::Vector2d& d) {
  const auto orient = [](const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r) {
    return (q - p).x() * (r - p).y() - (q - p).y() * (r - p).x();
  };
  const double d1 = orient(a, b, c), d2 = orient(a, b, d), d3 = orient(c, d, a), d4 = orient(c, d, b);
  return ((d1 > 1e-12 && d2 < -1e-12) || (d1 < -1e-12 && d2 > 1e-12)) && ((d3 > 1e-12 && d4 < -1e-12) || (d3 < -1e-12 && d4 > 1e-12));
}

// Ear clipping in the face's plane. Inner loops (an opening in a wall, a column's foot in the
// floor) are bridged into the outer loop first: each hole joined to the polygon by its
// shortest segment that crosses no edge, walked round and back along the same segment.
void triangulate_face(const BRep& b, const BRep::Face& f, TriangleMesh& mesh, std::uint8_t material) {
  if (f.loops.empty()) return;
  const Eigen::Vector3d n = f.plane.head<3>();
  const Eigen::Vector3d ax = (std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ().cross(n) : Eigen::Vector3d::UnitX().cross(n)).normalized();
  const Eigen::Vector3d ay = n.cross(ax);
  const auto flat = [&](const Eigen::Vector3d& p) { return Eigen::Vector2d(p.dot(ax), p.dot(ay)); };
  std::vector<Eigen::Vector3d> poly = loop_points(b, f.loops[0]);
  std::vector<std::vector<Eigen::Vector3d>> holes;
  for (std::size_t k = 1; k < f.loops.size(); ++k) holes.push_back(loop_points(b, f.loops[k]));
  for (std::size_t h = 0; h < holes.size(); ++h) {
    const auto& hole = holes[h];
    const auto blocked = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& c) {
      const auto crosses_loop = [&](const std::vector<Eigen::Vector3d>& loop) {
        for (std::size_t i = 0; i < loop.size(); ++i) {
          if (segments_cross(a, c, flat(loop[i]), flat(loop[(i + 1) % loop.size()]))) return true;
        }
        return false;
      };
      if (crosses_loop(poly)) return true;
      for (std::size_t o = h; o < holes.size(); ++o) {
        if (crosses_loop(holes[o])) return true;
      }
      return false;
    };
    double best = std::numeric_limits<double>::infinity();
    std::size_t bi = 0, bj = 0;
    for (std::size_t i = 0; i < poly.size(); ++i) {
      for (std::size_t j = 0; j < hole.size(); ++j) {
        const double d = (flat(poly[i]) - flat(hole[j])).squaredNorm();
        if (d < best && !blocked(flat(poly[i]), flat(hole[j]))) {
          best = d;
          bi = i;
          bj = j;
        }
      }
    }
    if (!std::isfinite(best)) continue;  // no bridge: the hole stays covered
    std::vector<Eigen::Vector3d> joined(poly.begin(), poly.begin() + static_cast<std::ptrdiff_t>(bi) + 1);
    for (std::size_t k = 0; k <= hole.size(); ++k) joined.push_back(hole[(bj + k) % hole.size()]);
    joined.push_back(poly[bi]);
    joined.insert(joined.end(), poly.begin() + static_cast<std::ptrdiff_t>(bi) + 1, poly.end());
    poly = std::move(joined);
  }
  std::vector<Eigen::Vector2d> q;
  for (const auto& p : poly) q.push_back(flat(p));
  std::vector<int> idx(q.size());
  for (std::size_t i = 0; i < q.size(); ++i) idx[i] = static_cast<int>(i);
  const auto cross = [&](int a, int bb, int c) {
    const auto& A = q[static_cast<std::size_t>(a)];
    const auto& B = q[static_cast<std::size_t>(bb)];
    const auto& C = q[static_cast<std::size_t>(c)];
    return (B - A).x() * (C - A).y() - (B - A).y() * (C - A).x();
  };
  const auto emit = [&](int a, int bb, int c) {
    mesh.add_triangle(poly[static_cast<std::size_t>(a)].cast<float>(), poly[static_cast<std::size_t>(bb)].cast<float>(),
                      poly[static_cast<std::size_t>(c)].cast<float>(), material);
  };
  for (std::size_t guard = 0; idx.size() > 3 && guard < 100000; ++guard) {
    bool clipped = false;
    for (std::size_t i = 0; i < idx.size() && !clipped; ++i) {
      const int a = idx[(i + idx.size() - 1) % idx.size()], c0 = idx[i], c = idx[(i + 1) % idx.size()];
      if (cross(a, c0, c) <= 1e-12) continue;
      bool inside = false;
      for (const int k : idx) {
        if (k == a || k == c0 || k == c) continue;
        const auto& Q = q[static_cast<std::size_t>(k)];
        // A bridge's doubled vertex lies on the ear's corner, not inside it.
        if ((Q - q[static_cast<std::size_t>(a)]).norm() < 1e-12 || (Q - q[static_cast<std::size_t>(c0)]).norm() < 1e-12 ||
            (Q - q[static_cast<std::size_t>(c)]).norm() < 1e-12) {
          continue;
        }
        if (cross(a, c0, k) >= 0 && cross(c0, c, k) >= 0 && cross(c, a, k) >= 0) inside = true;
      }
      if (inside) continue;
      emit(a, c0, c);
      idx.erase(idx.begin() + static_cast<std::ptrdiff_t>(i));
      clipped = true;
    }
    if (!clipped) break;
  }
  if (idx.size() == 3) emit(idx[0], idx[1], idx[2]);
}

}  // namespace

json to_json(const BuildingModel& m) {
  json walls = json::array();
  for (const auto& w : m.walls) {
    walls.push_back({{"id", w.id}, {"room", w.room}, {"plane", vec(w.plane)}, {"start", vec(w.start)}, {"end", vec(w.end)},
                     {"width", w.width}, {"height", w.height}, {"inliers", w.inliers}, {"delta", w.delta}, {"rms", w.rms},
                     {"previous", w.previous}, {"next", w.next}, {"observed", w.observed}});
  }
  json columns = json::array();
  for (const auto& c : m.columns) {
    json item = {{"id", c.id}, {"room", c.room}, {"center", vec(c.center)}, {"z0", c.z0}, {"z1", c.z1},
                 {"fit_rms", c.fit_rms}, {"points", c.points}};
    if (c.shape == Column::Shape::circle) {
      item["shape"] = "circle";
      item["radius"] = c.radius;
    } else {
      item["shape"] = "box";
      item["size"] = vec(c.size);
      item["yaw_deg"] = c.yaw * 180.0 / M_PI;
    }
    columns.push_back(item);
  }
  json volumetric = json::array();
  for (const auto& v : m.volumetric_walls) {
    volumetric.push_back({{"id", v.id}, {"faces", {v.face_a, v.face_b}}, {"thickness", v.thickness}, {"overlap", v.overlap}});
  }
  json openings = json::array();
  for (const auto& o : m.openings) {
    json item = {{"id", o.id}, {"wall", o.wall}, {"faces", o.faces}, {"type", to_string(o.type)},
                 {"rectangle", {{"u", o.u0}, {"v", o.v0}, {"width", o.width()}, {"height", o.height()}}},
                 {"sides", {{"left", to_string(o.left)}, {"right", to_string(o.right)}, {"bottom", to_string(o.bottom)}, {"top", to_string(o.top)}}},
                 {"framed_by", o.molding ? "molding" : "recess"}, {"empty_share", o.empty_share}, {"occluded_share", o.occluded_share},
                 {"rooms", o.rooms}, {"constraints", o.constraints}};
    if (o.type == Opening::Type::door) item["state"] = to_string(o.state);
    if (o.state == Opening::State::closed) item["leaf_depth"] = o.leaf_depth;
    openings.push_back(item);
  }
  json links = json::array();
  for (const auto& [a, b] : m.room_links) links.push_back({a, b});
  json rooms = json::array();
  for (const auto& r : m.rooms) {
    json outline = json::array(), wall_ids = json::array(), column_ids = json::array();
    for (const auto& p : r.outline) outline.push_back(vec(p));
    for (const int k : r.walls) wall_ids.push_back(m.walls[static_cast<std::size_t>(k)].id);
    for (const int k : r.columns) column_ids.push_back(m.columns[static_cast<std::size_t>(k)].id);
    rooms.push_back({{"id", r.id}, {"floor_plane", vec(r.floor_plane)}, {"ceiling_plane", vec(r.ceiling_plane)},
                     {"floor_z", r.floor_z}, {"ceiling_z", r.ceiling_z}, {"area_m2", r.area}, {"outline", outline},
                     {"walls", wall_ids}, {"columns", column_ids}, {"stations", r.stations}, {"brep", brep_json(r.brep)}});
  }
  return {{"format", "tlsbim-model/1"},
          {"voxel_size", m.voxel_size},
          {"noise_sigma", m.noise_sigma},
          {"levels", json::array({{{"id", "level-0"}, {"rooms", rooms}}})},
          {"walls", walls},
          {"volumetric_walls", volumetric},
          {"columns", columns},
          {"openings", openings},
          {"room_links", links},
          {"notes", m.notes}};
}

Status write_model_json(const std::filesystem::path& path, const BuildingModel& model) {
  return write_json(path, to_json(model));
}

namespace {

Eigen::Vector2d vec2(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>()}; }
Eigen::Vector4d vec4(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>(), j.at(3).get<double>()}; }

template <class Enum>
Enum enum_of(const json& j, std::initializer_list<Enum> values) {
  const std::string name = j.get<std::string>();
  for (const Enum v : values) if (name == to_string(v)) return v;
  throw std::invalid_argument("unknown value \"" + printable(name) + "\"");
}

BuildingModel model_of(const json& j) {
  BuildingModel m;
  if (j.at("format").get<std::string>() != "tlsbim-model/1") throw std::invalid_argument("format is not tlsbim-model/1");
  m.voxel_size = j.value("voxel_size", 0.0);
  m.noise_sigma = j.value("noise_sigma", 0.0);
  for (const auto& w : j.at("walls")) {
    Wall wall;
    wall.id = w.at("id").get<std::string>();
    wall.room = w.at("room").get<std::string>();
    wall.plane = vec4(w.at("plane"));
    wall.start = vec2(w.at("start"));
    wall.end = vec2(w.at("end"));
    wall.width = w.at("width").get<double>();
    wall.height = w.at("height").get<double>();
    wall.inliers = w.value("inliers", std::size_t{0});
    wall.delta = w.value("delta", 0.0);
    wall.rms = w.value("rms", 0.0);
    wall.previous = w.value("previous", "");
    wall.next = w.value("next", "");
    wall.observed = w.value("observed", true);
    m.walls.push_back(wall);
  }
  for (const auto& c : j.at("columns")) {
    Column col;
    col.id = c.at("id").get<std::string>();
    col.room = c.at("room").get<std::string>();
    col.center = vec2(c.at("center"));
    col.z0 = c.at("z0").get<double>();
    col.z1 = c.at("z1").get<double>();
    col.fit_rms = c.value("fit_rms", 0.0);
    col.points = c.value("points", std::size_t{0});
    if (c.at("shape").get<std::string>() == "circle") {
      col.shape = Column::Shape::circle;
      col.radius = c.at("radius").get<double>();
    } else {
      col.shape = Column::Shape::box;
      col.size = vec2(c.at("size"));
      col.yaw = c.at("yaw_deg").get<double>() * M_PI / 180.0;
    }
    m.columns.push_back(col);
  }
  for (const auto& v : j.at("volumetric_walls")) {
    m.volumetric_walls.push_back({v.at("id").get<std::string>(), v.at("faces").at(0).get<std::string>(), v.at("faces").at(1).get<std::string>(),
                                  v.at("thickness").get<double>(), v.value("overlap", 0.0)});
  }
  using O = Opening;
  for (const auto& o : j.value("openings", json::array())) {
    Opening op;
    op.id = o.at("id").get<std::string>();
    op.wall = o.at("wall").get<std::string>();
    op.faces = o.value("faces", std::vector<std::string>{op.wall});
    op.type = enum_of(o.at("type"), {O::Type::door, O::Type::window, O::Type::passage});
    const json& r = o.at("rectangle");
    op.u0 = r.at("u").get<double>();
    op.v0 = r.at("v").get<double>();
    op.u1 = op.u0 + r.at("width").get<double>();
    op.v1 = op.v0 + r.at("height").get<double>();
    if (o.contains("sides")) {
      const json& s = o.at("sides");
      const std::initializer_list<O::Side> sides = {O::Side::none, O::Side::molding, O::Side::recess};
      op.left = enum_of(s.at("left"), sides), op.right = enum_of(s.at("right"), sides);
      op.bottom = enum_of(s.at("bottom"), sides), op.top = enum_of(s.at("top"), sides);
    }
    op.molding = o.value("framed_by", "recess") == "molding";
    if (o.contains("state")) op.state = enum_of(o.at("state"), {O::State::none, O::State::open, O::State::closed});
    op.leaf_depth = o.value("leaf_depth", 0.0);
    op.empty_share = o.value("empty_share", 0.0);
    op.occluded_share = o.value("occluded_share", 0.0);
    op.rooms = o.value("rooms", std::vector<std::string>{});
    op.constraints = o.value("constraints", std::vector<std::string>{});
    m.openings.push_back(op);
  }
  for (const auto& l : j.value("room_links", json::array())) m.room_links.emplace_back(l.at(0).get<std::string>(), l.at(1).get<std::string>());
  auto index_of = [](const auto& list, const std::string& id) {
    for (std::size_t i = 0; i < list.size(); ++i) if (list[i].id == id) return static_cast<int>(i);
    throw std::invalid_argument("\"" + printable(id) + "\" is listed by a room but not defined");
  };
  for (const auto& level : j.at("levels")) {
    for (const auto& r : level.at("rooms")) {
      Room room;
      room.id = r.at("id").get<std::string>();
      room.floor_plane = vec4(r.at("floor_plane"));
      room.ceiling_plane = vec4(r.at("ceiling_plane"));
      room.floor_z = r.at("floor_z").get<double>();
      room.ceiling_z = r.at("ceiling_z").get<double>();
      room.area = r.value("area_m2", 0.0);
      for (const auto& p : r.at("outline")) room.outline.push_back(vec2(p));
      for (const auto& id : r.at("walls")) room.walls.push_back(index_of(m.walls, id.get<std::string>()));
      for (const auto& id : r.at("columns")) room.columns.push_back(index_of(m.columns, id.get<std::string>()));
      room.stations = r.value("stations", std::vector<int>{});
      m.rooms.push_back(room);
    }
  }
  m.notes = j.value("notes", std::vector<std::string>{});
  return m;
}

}  // namespace

Result<BuildingModel> read_model_json(const std::filesystem::path& path) {
  auto j = read_json(path);
  if (!j) return j.error();
  try {
    return model_of(*j);
  } catch (const std::exception& e) {
    return make_error(Errc::invalid_data, path.string() + ": not a tlsbim-model/1 building model: " + e.what());
  }
}

TriangleMesh model_mesh(const BuildingModel& model) {
  TriangleMesh mesh;
  for (const auto& room : model.rooms) {
    for (const auto& f : room.brep.faces) triangulate_face(room.brep, f, mesh, static_cast<std::uint8_t>(f.kind));
  }
  return mesh;
}

Status write_model_obj(const std::filesystem::path& path, const BuildingModel& model) {
  return write_obj(path, model_mesh(model));
}

}  // namespace tlsbim::proc

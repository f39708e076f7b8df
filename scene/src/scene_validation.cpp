#include "scene_validation.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>
#include <tuple>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/scene/building.hpp"
#include "tlsbim/scene/geometry2d.hpp"
#include "tlsbim/scene/scene_mesh.hpp"

namespace tlsbim::sim {
namespace {

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}

std::string at_xy(double x, double y) { return "(" + fmt(x) + ", " + fmt(y) + ")"; }

// An object standing in the plan with a vertical extent, for intersection tests.
struct Solid {
  std::string label;  // e.g. "furniture[2] (T1)"
  Footprint footprint;
  double z0 = 0.0, z1 = 0.0;
};

class Validator {
 public:
  Validator(const Scene& scene, const SceneLines& lines) : s_(scene), lines_(lines), walls_(derive_walls(scene)) {}

  void run() {
    check_ids();
    check_openings();
    check_solids();
    check_wall_clutter();
    check_stations();
    check_plan_legs();
  }

 private:
  [[noreturn]] void fail(SceneErrc code, const std::vector<int>& lines, std::size_t index, const std::string& what) const {
    const int line = index < lines.size() ? lines[index] : -1;
    const std::string where = line >= 0 ? s_.source + ":" + std::to_string(line + 1) : s_.source;
    throw SceneException{code, where + ": " + what};
  }

  int room_index(const std::string& id) const {
    for (std::size_t i = 0; i < s_.rooms.size(); ++i) {
      if (s_.rooms[i].id == id) return static_cast<int>(i);
    }
    return -1;
  }

  const WallFace& face(int room, int edge) const {
    return *std::find_if(walls_.begin(), walls_.end(), [&](const WallFace& w) { return w.room == room && w.edge == edge; });
  }

  void check_ids() const {
    std::map<std::string, std::string> ids;  // id -> first user
    const auto claim = [&](const std::string& id, const std::string& label, const std::vector<int>& lines, std::size_t i) {
      const auto [it, fresh] = ids.emplace(id, label);
      if (!fresh) fail(SceneErrc::duplicate, lines, i, label + ": id '" + id + "' is already used by " + it->second);
    };
    for (std::size_t i = 0; i < s_.rooms.size(); ++i) claim(s_.rooms[i].id, "rooms[" + std::to_string(i) + "]", lines_.rooms, i);
    for (std::size_t i = 0; i < s_.openings.size(); ++i) claim(s_.openings[i].id, "openings[" + std::to_string(i) + "]", lines_.openings, i);
    for (std::size_t i = 0; i < s_.columns.size(); ++i) claim(s_.columns[i].id, "columns[" + std::to_string(i) + "]", lines_.columns, i);
    std::map<std::string, std::size_t> fm_ids, tags;
    for (std::size_t i = 0; i < s_.furniture.size(); ++i) {
      const auto& f = s_.furniture[i];
      const std::string label = "furniture[" + std::to_string(i) + "]";
      if (const auto [it, fresh] = fm_ids.emplace(f.fm_id, i); !fresh) {
        fail(SceneErrc::duplicate, lines_.furniture, i, label + ".fm_id: '" + f.fm_id + "' is already used by furniture[" + std::to_string(it->second) + "]");
      }
      std::string tag = f.tag;
      std::transform(tag.begin(), tag.end(), tag.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
      if (const auto [it, fresh] = tags.emplace(tag, i); !fresh) {
        fail(SceneErrc::duplicate, lines_.furniture, i, label + ".tag: '" + f.tag + "' is already on furniture[" + std::to_string(it->second) + "] (" + s_.furniture[it->second].fm_id + ")");
      }
    }
  }

  void check_openings() const {
    for (std::size_t i = 0; i < s_.openings.size(); ++i) {
      const Opening& o = s_.openings[i];
      const std::string label = "openings[" + std::to_string(i) + "] (" + o.id + ")";
      const int r = room_index(o.room);
      if (r < 0) fail(SceneErrc::bad_reference, lines_.openings, i, label + ".room: no room '" + o.room + "'");
      const Room& room = s_.rooms[static_cast<std::size_t>(r)];
      if (o.edge < 0 || o.edge >= static_cast<int>(room.outline.size())) {
        fail(SceneErrc::bad_value, lines_.openings, i, label + ".edge: " + std::to_string(o.edge) + " is out of range (room '" + room.id + "' has edges 0.." + std::to_string(room.outline.size() - 1) + ")");
      }
      const WallFace& w = face(r, o.edge);
      if (o.offset + o.width > w.length + 1e-9) {
        fail(SceneErrc::bad_opening, lines_.openings, i, label + ".width: offset " + fmt(o.offset) + " + width " + fmt(o.width) + " = " + fmt(o.offset + o.width) + " m is wider than its wall (" + w.id + " is " + fmt(w.length) + " m long)");
      }
      const double top = (o.type == OpeningType::window ? o.sill : 0.0) + o.height;
      const double room_height = room.ceiling - room.floor;
      if (top > room_height + 1e-9) {
        fail(SceneErrc::bad_opening, lines_.openings, i, label + ".height: top at " + fmt(top) + " m is higher than the room (" + fmt(room_height) + " m)");
      }
      if (o.molding) {
        const double mw = o.molding->width;
        if (o.offset - mw < 0 || o.offset + o.width + mw > w.length || top + mw > room_height) {
          fail(SceneErrc::bad_opening, lines_.openings, i, label + ".molding: a " + fmt(mw) + " m molding does not fit on " + w.id + " around the opening");
        }
      }
      if (o.type == OpeningType::window && o.recess >= w.thickness) {
        fail(SceneErrc::bad_opening, lines_.openings, i, label + ".recess: " + fmt(o.recess) + " m is not inside the " + fmt(w.thickness) + " m wall");
      }
    }
    for (const WallFace& w : walls_) {
      for (std::size_t a = 0; a < w.holes.size(); ++a) {
        for (std::size_t b = a + 1; b < w.holes.size(); ++b) {
          const WallHole& h = w.holes[a];
          const WallHole& k = w.holes[b];
          if (h.u0 < k.u1 && k.u0 < h.u1 && h.v0 < k.v1 && k.v0 < h.v1) {
            const auto later = static_cast<std::size_t>(std::max(h.opening, k.opening));
            const auto earlier = static_cast<std::size_t>(std::min(h.opening, k.opening));
            fail(SceneErrc::bad_opening, lines_.openings, later, "openings[" + std::to_string(later) + "] (" + s_.openings[later].id + ") overlaps openings[" + std::to_string(earlier) + "] (" + s_.openings[earlier].id + ") on wall " + w.id);
          }
        }
      }
    }
  }

  // Furniture, columns and clutter boxes: inside their room, clear of each other.
  void check_solids() {
    for (std::size_t i = 0; i < s_.columns.size(); ++i) {
      const Column& c = s_.columns[i];
      const std::string label = "columns[" + std::to_string(i) + "] (" + c.id + ")";
      const Footprint fp = c.shape == Column::Shape::circle ? Footprint::circle(c.center, c.radius)
                                                            : Footprint::rectangle(c.center, c.size, deg_to_rad(c.yaw_deg));
      const int r = s_.room_at(c.center.x(), c.center.y());
      if (r < 0) fail(SceneErrc::intersection, lines_.columns, i, label + ": centre " + at_xy(c.center.x(), c.center.y()) + " is outside every room");
      const Room& room = s_.rooms[static_cast<std::size_t>(r)];
      if (!inside_polygon(fp, room.outline)) fail(SceneErrc::intersection, lines_.columns, i, label + ": intersects a wall of room '" + room.id + "'");
      add_solid({label, fp, room.floor, room.ceiling}, lines_.columns, i);
    }
    for (std::size_t i = 0; i < s_.furniture.size(); ++i) {
      const FurnitureItem& f = s_.furniture[i];
      const std::string label = "furniture[" + std::to_string(i) + "] (" + f.fm_id + ")";
      const auto model = s_.catalog.find(f.model);
      if (model == s_.catalog.end()) fail(SceneErrc::bad_reference, lines_.furniture, i, label + ".model: no model '" + f.model + "' in the catalog");
      const int r = room_index(f.room);
      if (r < 0) fail(SceneErrc::bad_reference, lines_.furniture, i, label + ".room: no room '" + f.room + "'");
      const Room& room = s_.rooms[static_cast<std::size_t>(r)];
      const Footprint fp = furniture_footprint(model->second, f.x, f.y, deg_to_rad(f.yaw_deg));
      if (!point_in_polygon(room.outline, fp.center)) {
        fail(SceneErrc::intersection, lines_.furniture, i, label + ": pose " + at_xy(f.x, f.y) + " is not inside room '" + room.id + "'");
      }
      if (!inside_polygon(fp, room.outline)) {
        fail(SceneErrc::intersection, lines_.furniture, i, label + ": footprint intersects a wall of room '" + room.id + "' (" + nearest_wall(r, fp.center) + ")");
      }
      add_solid({label, fp, room.floor, room.floor + furniture_height(model->second)}, lines_.furniture, i);
    }
    for (std::size_t i = 0; i < s_.clutter.size(); ++i) {
      const auto* box = std::get_if<ClutterBox>(&s_.clutter[i]);
      if (box == nullptr) continue;
      const std::string label = "clutter[" + std::to_string(i) + "] (box)";
      const int r = room_index(box->room);
      if (r < 0) fail(SceneErrc::bad_reference, lines_.clutter, i, label + ".room: no room '" + box->room + "'");
      const Room& room = s_.rooms[static_cast<std::size_t>(r)];
      const Footprint fp = Footprint::rectangle(box->center.head<2>(), box->size.head<2>(), deg_to_rad(box->yaw_deg));
      if (!inside_polygon(fp, room.outline)) {
        fail(SceneErrc::intersection, lines_.clutter, i, label + ": footprint intersects a wall of room '" + room.id + "' (" + nearest_wall(r, fp.center) + ")");
      }
      const double z0 = box->center.z() - 0.5 * box->size.z(), z1 = box->center.z() + 0.5 * box->size.z();
      if (z0 < room.floor - 1e-9 || z1 > room.ceiling + 1e-9) {
        fail(SceneErrc::intersection, lines_.clutter, i, label + ": spans z " + fmt(z0) + ".." + fmt(z1) + " m, outside floor and ceiling of room '" + room.id + "'");
      }
      add_solid({label, fp, z0, z1}, lines_.clutter, i);
    }
  }

  void add_solid(Solid solid, const std::vector<int>& lines, std::size_t index) {
    for (const Solid& other : solids_) {
      const bool z_overlap = solid.z0 < other.z1 && other.z0 < solid.z1;
      if (z_overlap && overlaps(solid.footprint, other.footprint)) {
        fail(SceneErrc::intersection, lines, index, solid.label + " intersects " + other.label);
      }
    }
    solids_.push_back(std::move(solid));
  }

  std::string nearest_wall(int room, const Eigen::Vector2d& p) const {
    const Room& r = s_.rooms[static_cast<std::size_t>(room)];
    std::size_t best = 0;
    double best_d = 1e300;
    for (std::size_t e = 0; e < r.outline.size(); ++e) {
      const double d = distance_to_segment(p, r.outline[e], r.outline[(e + 1) % r.outline.size()]);
      if (d < best_d) {
        best_d = d;
        best = e;
      }
    }
    return "edge " + std::to_string(best);
  }

  void check_wall_clutter() const {
    for (std::size_t i = 0; i < s_.clutter.size(); ++i) {
      const std::string label = "clutter[" + std::to_string(i) + "]";
      if (const auto* c = std::get_if<Curtain>(&s_.clutter[i])) {
        const Opening* o = s_.find_opening(c->opening);
        if (o == nullptr) fail(SceneErrc::bad_reference, lines_.clutter, i, label + " (curtain).opening: no opening '" + c->opening + "'");
        if (o->type == OpeningType::passage) fail(SceneErrc::bad_reference, lines_.clutter, i, label + " (curtain): opening '" + o->id + "' is a passage");
      } else if (const auto* p = std::get_if<Picture>(&s_.clutter[i])) {
        const int r = room_index(p->room);
        if (r < 0) fail(SceneErrc::bad_reference, lines_.clutter, i, label + " (picture).room: no room '" + p->room + "'");
        const Room& room = s_.rooms[static_cast<std::size_t>(r)];
        if (p->edge < 0 || p->edge >= static_cast<int>(room.outline.size())) {
          fail(SceneErrc::bad_value, lines_.clutter, i, label + " (picture).edge: " + std::to_string(p->edge) + " is out of range for room '" + room.id + "'");
        }
        const WallFace& w = face(r, p->edge);
        if (p->offset + p->width > w.length || p->bottom + p->height > room.ceiling - room.floor) {
          fail(SceneErrc::intersection, lines_.clutter, i, label + " (picture): does not fit on wall " + w.id);
        }
        for (const WallHole& h : w.holes) {
          if (p->offset < h.u1 && h.u0 < p->offset + p->width && p->bottom < h.v1 && h.v0 < p->bottom + p->height) {
            fail(SceneErrc::intersection, lines_.clutter, i, label + " (picture): hangs over opening '" + s_.openings[static_cast<std::size_t>(h.opening)].id + "' on wall " + w.id);
          }
        }
      } else if (const auto* k = std::get_if<Skirting>(&s_.clutter[i])) {
        for (const auto& id : k->rooms) {
          if (room_index(id) < 0) fail(SceneErrc::bad_reference, lines_.clutter, i, label + " (skirting).rooms: no room '" + id + "'");
        }
      }
    }
  }

  void check_stations() const {
    const auto check_point = [&](double x, double y, const std::string& label, const std::vector<int>& lines, std::size_t i) {
      if (s_.room_at(x, y) < 0) fail(SceneErrc::bad_station, lines, i, label + ": " + at_xy(x, y) + " is outside every room");
      for (const Solid& solid : solids_) {
        if (contains(solid.footprint, {x, y}, kStationClearance)) {
          fail(SceneErrc::bad_station, lines, i, label + ": " + at_xy(x, y) + " is inside or within " + fmt(kStationClearance) + " m of " + solid.label);
        }
      }
    };
    for (std::size_t i = 0; i < s_.stations.size(); ++i) {
      check_point(s_.stations[i].x, s_.stations[i].y, "stations[" + std::to_string(i) + "]", lines_.stations, i);
    }
    if (lines_.robot_start >= 0) {
      check_point(s_.robot.start.x(), s_.robot.start.y(), "robot.start", {lines_.robot_start}, 0);
    }
  }

  // The base drives straight from robot.start to stations[0], then station to station. A leg
  // may leave a room only through an open door or a passage, its centre line at least
  // kDoorwayClearance from the jambs; crossing a face anywhere else is driving through a wall.
  void check_plan_legs() const {
    FloorObstacles solids = floor_obstacles(s_);
    solids.walls.clear();  // walls are checked by their crossings, with the doorway clearance
    Eigen::Vector2d from(s_.robot.start.x(), s_.robot.start.y());
    std::string from_label = "robot.start";
    for (std::size_t i = 0; i < s_.stations.size(); ++i) {
      const Eigen::Vector2d to(s_.stations[i].x, s_.stations[i].y);
      const std::string to_label = "stations[" + std::to_string(i) + "]";
      const std::string leg = "plan leg " + from_label + " " + at_xy(from.x(), from.y()) + " -> " + to_label + " " + at_xy(to.x(), to.y());
      const double length = (to - from).norm();
      const WallFace* first = nullptr;  // the wall the base would hit first along the leg
      double first_t = 2.0, first_u = 0.0;
      for (const WallFace& w : walls_) {
        const auto crossing = crossing_of(from, to, w);
        if (!crossing || crossing->first >= first_t) continue;
        if (const auto along_face = doorway_clearance(w, crossing->second)) {
          // Clearance across the leg: a leg crossing the face obliquely passes the jamb closer
          // than the distance along the face.
          const Eigen::Vector2d leg_direction = (to - from) / length;
          const double jamb = *along_face * std::abs(leg_direction.x() * w.direction.y() - leg_direction.y() * w.direction.x());
          const double drift = sideways_drift(crossing->first * length);
          if (jamb < kDoorwayClearance + drift) {
            const Eigen::Vector2d at = w.p0 + crossing->second * w.direction;
            fail(SceneErrc::bad_station, lines_.stations, i,
                 leg + " passes " + w.id + "'s doorway at " + at_xy(at.x(), at.y()) + ", " + fmt(jamb) + " m from a jamb and " +
                     fmt(crossing->first * length) + " m into the leg, where the odometry's heading drift (" +
                     fmt(s_.robot.odometry_drift.yaw_deg_per_m) + " deg/m) carries the base up to " + fmt(drift) + " m sideways: it needs " +
                     fmt(kDoorwayClearance + drift) + " m (start the leg on the door's axis or add a station in front of the door)");
          }
          continue;
        }
        first = &w;
        std::tie(first_t, first_u) = *crossing;
      }
      if (first == nullptr) check_leg_against_solids(solids, from, from_label, to, to_label, i);
      if (first != nullptr) {
        const Eigen::Vector2d at = first->p0 + first_u * first->direction;
        fail(SceneErrc::bad_station, lines_.stations, i,
             leg + " crosses wall " + first->id + " at " + at_xy(at.x(), at.y()) +
                 ", not through an open door (the base drives straight between stations; add a station in the doorway)");
      }
      from = to;
      from_label = to_label;
    }
  }

  // Columns, furniture and boxes on the floor stop the base too (floor_obstacles.hpp).
  void check_leg_against_solids(const FloorObstacles& solids, const Eigen::Vector2d& from, const std::string& from_label,
                                const Eigen::Vector2d& to, const std::string& to_label, std::size_t i) const {
    const double length = (to - from).norm();
    const int steps = std::max(1, static_cast<int>(std::ceil(length / 0.02)));
    for (int k = 0; k <= steps; ++k) {
      const Eigen::Vector2d p = from + (to - from) * (static_cast<double>(k) / steps);
      const Clearance c = nearest_obstacle(solids, p);
      if (c.distance < kBaseCollisionRadius) {
        fail(SceneErrc::bad_station, lines_.stations, i,
             "plan leg " + from_label + " " + at_xy(from.x(), from.y()) + " -> " + to_label + " " + at_xy(to.x(), to.y()) + " runs into " + c.what +
                 " at " + at_xy(p.x(), p.y()) + " (the base needs " + fmt(kBaseCollisionRadius) + " m on each side of its path)");
      }
    }
  }

  // Where the segment a-b crosses the face's line segment, if it does: (t along the leg, u along the face).
  static std::optional<std::pair<double, double>> crossing_of(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const WallFace& w) {
    const Eigen::Vector2d d = b - a, e = w.p1 - w.p0;
    const double denom = d.x() * e.y() - d.y() * e.x();
    if (std::abs(denom) < 1e-12) return std::nullopt;  // parallel: runs along the wall, never through it
    const Eigen::Vector2d r = w.p0 - a;
    const double t = (r.x() * e.y() - r.y() * e.x()) / denom;  // along the leg
    const double s = (r.x() * d.y() - r.y() * d.x()) / denom;  // along the face
    if (t < 0.0 || t > 1.0 || s < 0.0 || s > 1.0) return std::nullopt;
    return std::make_pair(t, s * w.length);
  }

  // Where the face is crossed `u` along it through the floor-level hole of an open door or a
  // passage: the distance from there to the nearer jamb; none elsewhere.
  std::optional<double> doorway_clearance(const WallFace& w, double u) const {
    for (const WallHole& h : w.holes) {
      if (sim::passable(s_.openings[static_cast<std::size_t>(h.opening)]) && h.v0 <= 1e-6 && u >= h.u0 && u <= h.u1) {
        return std::min(u - h.u0, h.u1 - u);
      }
    }
    return std::nullopt;
  }

  // How far sideways the base may have drifted `distance` into a leg: its odometry's heading
  // error grows by a bias drawn per leg (sigma yaw_deg_per_m, odometry.cpp), so the track
  // bends away by bias * d^2 / 2; two sigmas of that.
  double sideways_drift(double distance) const {
    return 2.0 * 0.5 * deg_to_rad(s_.robot.odometry_drift.yaw_deg_per_m) * distance * distance;
  }

  const Scene& s_;
  const SceneLines& lines_;
  std::vector<WallFace> walls_;
  std::vector<Solid> solids_;
};

}  // namespace

void validate_scene(const Scene& scene, const SceneLines& lines) { Validator(scene, lines).run(); }

}  // namespace tlsbim::sim

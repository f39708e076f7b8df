#include "tlsbim/scene/ground_truth.hpp"

#include <nlohmann/json.hpp>
#include <set>

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/scene/geometry2d.hpp"
#include "tlsbim/scene/scene_mesh.hpp"

namespace tlsbim::sim {
namespace {

using nlohmann::json;

json xy(const Eigen::Vector2d& p) { return json::array({p.x(), p.y()}); }

std::string mesh_file(const std::string& model) { return "furniture/" + model + ".ply"; }

}  // namespace

GroundTruth derive_ground_truth(const Scene& scene) {
  GroundTruth gt;
  gt.scene = scene.name;
  gt.walls = derive_walls(scene);
  for (const auto& item : scene.furniture) {
    GtFurniture f;
    f.fm_id = item.fm_id;
    f.model = item.model;
    f.cls = scene.catalog.at(item.model).cls;
    f.room = item.room;
    f.tag = item.tag;
    const Room* room = scene.find_room(item.room);
    f.T_world_item = pose_from_xyz_yaw(item.x, item.y, room != nullptr ? room->floor : 0.0, deg_to_rad(item.yaw_deg));
    gt.furniture.push_back(f);
  }
  std::set<std::pair<int, int>> links;
  for (const auto& w : gt.walls) {
    for (const auto& h : w.holes) {
      const Opening& o = scene.openings[static_cast<std::size_t>(h.opening)];
      if (o.type == OpeningType::window) continue;
      for (const int g : w.neighbours) {
        const WallFace& other = gt.walls[static_cast<std::size_t>(g)];
        const bool through = std::any_of(other.holes.begin(), other.holes.end(), [&](const WallHole& k) { return k.opening == h.opening; });
        if (through) links.emplace(std::min(w.room, other.room), std::max(w.room, other.room));
      }
    }
  }
  gt.room_links.assign(links.begin(), links.end());
  return gt;
}

json to_json(const Scene& scene, const GroundTruth& gt) {
  json doc;
  doc["format"] = "tlsbim-ground-truth/1";
  doc["scene"] = scene.name;
  json rooms = json::array();
  for (std::size_t r = 0; r < scene.rooms.size(); ++r) {
    const Room& room = scene.rooms[r];
    json outline = json::array();
    for (const auto& p : room.outline) outline.push_back(xy(p));
    json neighbours = json::array();
    for (const auto& [a, b] : gt.room_links) {
      if (a == static_cast<int>(r)) neighbours.push_back(scene.rooms[static_cast<std::size_t>(b)].id);
      if (b == static_cast<int>(r)) neighbours.push_back(scene.rooms[static_cast<std::size_t>(a)].id);
    }
    rooms.push_back({{"id", room.id}, {"floor", room.floor}, {"ceiling", room.ceiling}, {"outline", outline},
                     {"area_m2", signed_area(room.outline)}, {"neighbours", neighbours}});
  }
  doc["rooms"] = rooms;

  json walls = json::array();
  for (const auto& w : gt.walls) {
    const Eigen::Vector3d n(w.inward_normal.x(), w.inward_normal.y(), 0.0);
    const double d = -n.head<2>().dot(w.p0);
    json neighbours = json::array();
    for (const int g : w.neighbours) neighbours.push_back(gt.walls[static_cast<std::size_t>(g)].id);
    walls.push_back({{"id", w.id},
                     {"room", scene.rooms[static_cast<std::size_t>(w.room)].id},
                     {"edge", w.edge},
                     {"start", xy(w.p0)},
                     {"end", xy(w.p1)},
                     {"plane", json::array({n.x(), n.y(), n.z(), d})},
                     {"width", w.length},
                     {"height", w.ceiling - w.floor},
                     {"floor", w.floor},
                     {"ceiling", w.ceiling},
                     {"thickness", w.thickness},
                     {"exterior", w.exterior},
                     {"neighbour_faces", neighbours}});
  }
  doc["walls"] = walls;

  json openings = json::array();
  for (const auto& o : scene.openings) {
    const Room* room = scene.find_room(o.room);
    json item = {{"id", o.id},
                 {"wall", o.room + "/w" + std::to_string(o.edge)},
                 {"type", to_string(o.type)},
                 {"u", o.offset},
                 {"v", o.type == OpeningType::window ? o.sill : 0.0},
                 {"width", o.width},
                 {"height", o.height},
                 {"room", room != nullptr ? room->id : o.room}};
    if (o.type == OpeningType::door) item["state"] = o.state == DoorState::open ? "open" : "closed";
    if (o.type == OpeningType::window) item["glass"] = o.glass;
    item["molding"] = o.molding ? json{{"width", o.molding->width}, {"depth", o.molding->depth},
                                       {"sides", o.molding->both_sides ? "both" : "room"}}
                                : json(nullptr);
    openings.push_back(item);
  }
  doc["openings"] = openings;

  json columns = json::array();
  for (const auto& c : scene.columns) {
    const int r = scene.room_at(c.center.x(), c.center.y());
    const Room& room = scene.rooms[static_cast<std::size_t>(std::max(r, 0))];
    json item = {{"id", c.id}, {"center", xy(c.center)}, {"room", room.id}, {"z0", room.floor}, {"z1", room.ceiling}};
    if (c.shape == Column::Shape::circle) {
      item["shape"] = "circle";
      item["radius"] = c.radius;
    } else {
      item["shape"] = "box";
      item["size"] = xy(c.size);
      item["yaw_deg"] = c.yaw_deg;
    }
    columns.push_back(item);
  }
  doc["columns"] = columns;

  json furniture = json::array();
  for (const auto& f : gt.furniture) {
    furniture.push_back({{"fm_id", f.fm_id},
                         {"class", to_string(f.cls)},
                         {"model", f.model},
                         {"room", f.room},
                         {"tag", f.tag},
                         {"T_world_item", to_row_major(f.T_world_item)},
                         {"mesh", mesh_file(f.model)}});
  }
  doc["furniture"] = furniture;
  return doc;
}

Status write_ground_truth(const std::filesystem::path& dir, const Scene& scene) {
  if (Status s = ensure_directory(dir / "furniture"); !s) return s;
  const GroundTruth gt = derive_ground_truth(scene);
  std::set<std::string> written;
  for (const auto& f : gt.furniture) {
    if (!written.insert(f.model).second) continue;
    if (Status s = write_ply(dir / mesh_file(f.model), make_furniture_mesh(scene.catalog.at(f.model))); !s) return s;
  }
  return write_json(dir / "ground_truth.json", to_json(scene, gt));
}

}  // namespace tlsbim::sim

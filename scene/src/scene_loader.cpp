#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/scene/scanner_profiles.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "scene_validation.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/common/yaml_map.hpp"
#include "tlsbim/scene/geometry2d.hpp"

#ifndef TLSBIM_SCENE_DIR
#define TLSBIM_SCENE_DIR ""
#endif

namespace tlsbim::sim {
namespace {

class SceneCategory final : public std::error_category {
 public:
  const char* name() const noexcept override { return "tlsbim.scene"; }
  std::string message(int value) const override {
    switch (static_cast<SceneErrc>(value)) {
      case SceneErrc::syntax: return "scene file is not valid YAML";
      case SceneErrc::unknown_key: return "unknown key";
      case SceneErrc::missing_key: return "missing key";
      case SceneErrc::bad_value: return "bad value";
      case SceneErrc::bad_outline: return "bad room outline";
      case SceneErrc::bad_opening: return "bad opening";
      case SceneErrc::intersection: return "objects intersect";
      case SceneErrc::duplicate: return "duplicate id";
      case SceneErrc::bad_reference: return "unknown reference";
      case SceneErrc::bad_station: return "bad station";
      case SceneErrc::not_found: return "scene not found";
    }
    return "scene error";
  }
};

YamlCodes scene_codes() {
  return {make_error_code(SceneErrc::syntax), make_error_code(SceneErrc::unknown_key), make_error_code(SceneErrc::missing_key),
          make_error_code(SceneErrc::bad_value)};
}

std::string where(const std::string& source, int line) { return yaml_where(source, line); }

std::string indexed(const std::string& list, std::size_t i) { return list + "[" + std::to_string(i) + "]"; }

YAML::Node sequence(YamlMap& top, const char* key, bool required) {
  if (!required && !top.has(key)) return YAML::Node(YAML::NodeType::Sequence);
  YAML::Node n = top.node(key);
  if (!n.IsSequence()) top.fail(SceneErrc::bad_value, key, "expected a list");
  return n;
}

void parse_scanner(YamlMap r, ScannerModel& s) {
  if (r.has("profile")) {
    const std::string name = r.text("profile");
    if (Status st = apply_scanner_profile(name, s); !st) r.fail(SceneErrc::bad_value, "profile", st.error().message);
  }
  s.horizontal_step_deg = r.positive("horizontal_step_deg", s.horizontal_step_deg);
  s.vertical_step_deg = r.positive("vertical_step_deg", s.vertical_step_deg);
  if (s.horizontal_step_deg > 45 || s.vertical_step_deg > 45) {
    r.fail(SceneErrc::bad_value, s.horizontal_step_deg > 45 ? "horizontal_step_deg" : "vertical_step_deg",
           "angular step above 45 degrees is not a scan");
  }
  if (r.has("vertical_fov_deg")) {
    const auto fov = r.numbers("vertical_fov_deg", 2, 2);
    if (!(fov[0] < fov[1]) || fov[0] < -90 || fov[1] > 90) {
      r.fail(SceneErrc::bad_value, "vertical_fov_deg", "expected [min, max] with -90 <= min < max <= 90");
    }
    s.vertical_fov_min_deg = fov[0];
    s.vertical_fov_max_deg = fov[1];
  }
  s.height = r.positive("height", s.height);
  s.range_noise = r.non_negative("range_noise", s.range_noise);
  s.range_noise_per_m = r.non_negative("range_noise_per_m", s.range_noise_per_m);
  s.max_range = r.positive("max_range", s.max_range);
  s.mixed_pixels = r.boolean("mixed_pixels", s.mixed_pixels);
  s.tilt_deg = r.non_negative("tilt_deg", s.tilt_deg);
  if (s.tilt_deg > 30) r.fail(SceneErrc::bad_value, "tilt_deg", "a scanner tilted more than 30 degrees is not scanning a room");
  s.tilt_azimuth_deg = r.number("tilt_azimuth_deg", s.tilt_azimuth_deg);
  if (r.has("self_returns")) {
    const YAML::Node n = r.node("self_returns");
    if (n.IsScalar()) {
      if (!r.boolean("self_returns", false)) s.self_returns.reset();
      else if (!s.self_returns) s.self_returns = SelfReturns{};
    } else {
      YamlMap d = r.child("self_returns");
      SelfReturns ring = s.self_returns.value_or(SelfReturns{});
      ring.depth = d.positive("depth", ring.depth);
      ring.inner_radius = d.positive("inner_radius", ring.inner_radius);
      ring.outer_radius = d.positive("outer_radius", ring.outer_radius);
      if (!(ring.inner_radius < ring.outer_radius)) d.fail(SceneErrc::bad_value, "outer_radius", "must be larger than inner_radius");
      d.finish();
      s.self_returns = ring;
    }
  }
  s.wall_bow = r.non_negative("wall_bow", s.wall_bow);
  if (s.wall_bow > 0.05) r.fail(SceneErrc::bad_value, "wall_bow", "a bulge of more than 5 cm is not a wall");
  s.dropout_intensity = r.non_negative("dropout_intensity", s.dropout_intensity);
  s.dropout_probability = r.non_negative("dropout_probability", s.dropout_probability);
  if (s.dropout_probability > 1) r.fail(SceneErrc::bad_value, "dropout_probability", "a probability is at most 1");
  s.inclinometer_sigma_deg = r.non_negative("inclinometer_sigma_deg", s.inclinometer_sigma_deg);
  s.inclinometer_range_deg = r.non_negative("inclinometer_range_deg", s.inclinometer_range_deg);
  r.finish();
}

void parse_robot(YamlMap r, RobotModel& robot, bool& has_start) {
  has_start = r.has("start");
  if (has_start) {
    const auto v = r.numbers("start", 2, 3);
    robot.start = {v[0], v[1], v.size() > 2 ? v[2] : 0.0};
  }
  if (r.has("odometry_drift")) {
    YamlMap d = r.child("odometry_drift");
    robot.odometry_drift.distance_pct = d.non_negative("distance_pct", robot.odometry_drift.distance_pct);
    robot.odometry_drift.yaw_deg_per_m = d.non_negative("yaw_deg_per_m", robot.odometry_drift.yaw_deg_per_m);
    d.finish();
  }
  robot.max_speed = r.positive("max_speed", robot.max_speed);
  r.finish();
}

FurnitureModel parse_model(YamlMap r, const std::string& name) {
  FurnitureModel m;
  m.name = name;
  const std::string cls = r.text("class");
  if (cls == "table") {
    m.cls = FurnitureClass::table;
    const Eigen::Vector3d top = r.vec3("top");
    if ((top.array() <= 0).any()) r.fail(SceneErrc::bad_value, "top", "length, width and thickness must be positive");
    m.top = top;
    m.height = r.positive("height");
    m.legs = r.has("legs") ? r.integer("legs") : 4;
    if (m.legs != 1 && m.legs != 4) r.fail(SceneErrc::bad_value, "legs", "tables have 4 legs or 1 pedestal");
    m.leg = r.positive("leg", 0.05);
    if (m.height <= m.top.z()) r.fail(SceneErrc::bad_value, "height", "must exceed the top's thickness");
    if (2 * m.leg >= std::min(m.top.x(), m.top.y())) r.fail(SceneErrc::bad_value, "leg", "legs wider than the top");
  } else if (cls == "chair") {
    m.cls = FurnitureClass::chair;
    const std::string pattern = r.text("pattern");
    if (pattern != "discrete" && pattern != "continuous") {
      r.fail(SceneErrc::bad_value, "pattern", "expected discrete or continuous, got '" + pattern + "'");
    }
    m.continuous = pattern == "continuous";
    const Eigen::Vector2d seat = r.vec2("seat");
    if ((seat.array() <= 0).any()) r.fail(SceneErrc::bad_value, "seat", "seat size must be positive");
    m.seat = seat;
    m.seat_height = r.positive("seat_height");
    m.back_height = r.positive("back_height");
    if (m.back_height <= m.seat_height) r.fail(SceneErrc::bad_value, "back_height", "must exceed seat_height");
    if (m.continuous) {
      m.arms = r.integer("arms");
      if (m.arms < 3 || m.arms > 8) r.fail(SceneErrc::bad_value, "arms", "a star base has 3 to 8 arms");
      m.arm_length = r.positive("arm_length");
    } else {
      m.legs = r.integer("legs");
      if (m.legs != 4) r.fail(SceneErrc::bad_value, "legs", "discrete chairs have 4 legs");
      m.leg = r.positive("leg", 0.03);
      if (2 * m.leg >= std::min(seat.x(), seat.y())) r.fail(SceneErrc::bad_value, "leg", "legs wider than the seat");
    }
  } else if (cls == "wardrobe") {
    m.cls = FurnitureClass::wardrobe;
    const Eigen::Vector3d size = r.vec3("size");
    if ((size.array() <= 0).any()) r.fail(SceneErrc::bad_value, "size", "sizes must be positive");
    m.size = size;
  } else if (cls == "basket") {
    m.cls = FurnitureClass::basket;
    const std::string section = r.text("section");
    if (section == "circle") {
      m.round_section = true;
      m.radius = r.positive("radius");
    } else if (section == "box") {
      m.round_section = false;
      const Eigen::Vector2d size = r.vec2("size");
      if ((size.array() <= 0).any()) r.fail(SceneErrc::bad_value, "size", "sizes must be positive");
      m.section = size;
    } else {
      r.fail(SceneErrc::bad_value, "section", "expected circle or box, got '" + section + "'");
    }
    m.height = r.positive("height");
  } else {
    r.fail(SceneErrc::bad_value, "class", "expected table, chair, wardrobe or basket, got '" + cls + "'");
  }
  r.finish();
  return m;
}

Opening parse_opening(YamlMap r) {
  Opening o;
  o.id = r.text("id");
  const std::string type = r.text("type");
  if (type == "door") {
    o.type = OpeningType::door;
  } else if (type == "window") {
    o.type = OpeningType::window;
  } else if (type == "passage") {
    o.type = OpeningType::passage;
  } else {
    r.fail(SceneErrc::bad_value, "type", "expected door, window or passage, got '" + type + "'");
  }
  o.room = r.text("room");
  o.edge = r.integer("edge");
  o.offset = r.number("offset");
  if (o.offset < 0) r.fail(SceneErrc::bad_opening, "offset", "must not be negative: the opening would start before its wall");
  o.width = r.positive("width");
  o.height = r.positive("height");
  if (o.type == OpeningType::window) {
    if (!r.has("sill")) r.fail(SceneErrc::missing_key, "sill", "a window needs a sill height");
    o.sill = r.non_negative("sill", 0.0);
    o.recess = r.non_negative("recess", 0.0);
    o.glass = r.boolean("glass", true);
  } else {
    for (const char* key : {"sill", "recess", "glass"}) {
      if (r.has(key)) r.fail(SceneErrc::bad_value, key, "applies to windows only");
    }
  }
  if (o.type == OpeningType::door) {
    const std::string state = r.text("state");
    if (state == "open") {
      o.state = DoorState::open;
    } else if (state == "closed") {
      o.state = DoorState::closed;
    } else {
      r.fail(SceneErrc::bad_value, "state", "expected open or closed, got '" + state + "'");
    }
    o.leaf_angle_deg = r.number("leaf_angle_deg", 90.0);
    if (o.leaf_angle_deg < 0 || o.leaf_angle_deg > 180) r.fail(SceneErrc::bad_value, "leaf_angle_deg", "must be within 0..180");
  } else {
    for (const char* key : {"state", "leaf_angle_deg"}) {
      if (r.has(key)) r.fail(SceneErrc::bad_value, key, "applies to doors only");
    }
  }
  if (r.has("molding")) {
    const YAML::Node n = r.node("molding");
    if (n.IsScalar() && n.Scalar() == "none") {
      o.molding.reset();
    } else {
      YamlMap mr = r.child("molding");
      Molding molding;
      molding.width = mr.positive("width");
      molding.depth = mr.positive("depth");
      const std::string sides = mr.text("sides", "room");
      if (sides != "room" && sides != "both") mr.fail(SceneErrc::bad_value, "sides", "expected room or both, got '" + sides + "'");
      molding.both_sides = sides == "both";
      mr.finish();
      o.molding = molding;
    }
  }
  r.finish();
  return o;
}

Clutter parse_clutter(YamlMap r) {
  const std::string type = r.text("type");
  if (type == "box") {
    ClutterBox b;
    b.room = r.text("room");
    b.center = r.vec3("center");
    b.size = r.vec3("size");
    if ((b.size.array() <= 0).any()) r.fail(SceneErrc::bad_value, "size", "sizes must be positive");
    b.yaw_deg = r.number("yaw_deg", 0.0);
    r.finish();
    return b;
  }
  if (type == "curtain") {
    Curtain c;
    c.opening = r.text("opening");
    c.cover = r.positive("cover");
    if (c.cover > 1.0) r.fail(SceneErrc::bad_value, "cover", "is a share of the opening, at most 1");
    r.finish();
    return c;
  }
  if (type == "picture") {
    Picture p;
    p.room = r.text("room");
    p.edge = r.integer("edge");
    p.offset = r.number("offset");
    if (p.offset < 0) r.fail(SceneErrc::bad_value, "offset", "must not be negative");
    p.width = r.positive("width");
    p.height = r.positive("height");
    p.bottom = r.non_negative("bottom", 0.0);
    p.depth = r.positive("depth");
    r.finish();
    return p;
  }
  if (type == "skirting") {
    Skirting s;
    const YAML::Node rooms = r.node("rooms");
    if (rooms.IsScalar() && rooms.Scalar() == "all") {
      s.rooms.clear();
    } else if (rooms.IsSequence()) {
      for (const auto& n : rooms) s.rooms.push_back(n.as<std::string>());
      if (s.rooms.empty()) r.fail(SceneErrc::bad_value, "rooms", "an empty list skirts nothing; use 'all' or name rooms");
    } else {
      r.fail(SceneErrc::bad_value, "rooms", "expected 'all' or a list of room ids");
    }
    s.height = r.positive("height");
    s.depth = r.positive("depth");
    r.finish();
    return s;
  }
  r.fail(SceneErrc::bad_value, "type", "expected box, curtain, picture or skirting, got '" + type + "'");
}

Scene parse(const std::string& text, const std::string& source, SceneLines& lines) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw SceneException{SceneErrc::syntax, where(source, e.mark.line) + ": not valid YAML: " + e.msg};
  }
  if (!root.IsMap()) throw SceneException{SceneErrc::syntax, source + ": expected a YAML mapping at the top level"};

  Scene scene;
  scene.source = source;
  scene.catalog = builtin_catalog();
  YamlMap top(source, root, "", scene_codes());

  scene.name = top.text("scene");
  if (!std::regex_match(scene.name, std::regex("[a-z0-9-]+"))) {
    top.fail(SceneErrc::bad_value, "scene", "name must match [a-z0-9-]+, got '" + scene.name + "'");
  }
  scene.description = top.text("description", "");
  if (top.has("seed")) {
    const YAML::Node n = top.node("seed");
    try {
      scene.seed = n.as<std::uint64_t>();
    } catch (const YAML::Exception&) {
      top.fail(SceneErrc::bad_value, "seed", "expected a non-negative integer");
    }
  }
  if (top.has("scanner")) parse_scanner(YamlMap(source, top.node("scanner"), "scanner", scene_codes()), scene.scanner);
  bool has_start = false;
  if (top.has("robot")) parse_robot(YamlMap(source, top.node("robot"), "robot", scene_codes()), scene.robot, has_start);
  if (top.has("rfid")) {
    YamlMap r(source, top.node("rfid"), "rfid", scene_codes());
    scene.rfid.read_range = r.positive("read_range", scene.rfid.read_range);
    scene.rfid.wall_attenuation_db = r.non_negative("wall_attenuation_db", scene.rfid.wall_attenuation_db);
    r.finish();
  }
  if (top.has("walls")) {
    YamlMap r(source, top.node("walls"), "walls", scene_codes());
    scene.walls.thickness = r.positive("thickness", scene.walls.thickness);
    scene.walls.exterior_thickness = r.positive("exterior_thickness", scene.walls.exterior_thickness);
    r.finish();
  }

  const YAML::Node rooms = sequence(top, "rooms", true);
  if (rooms.size() == 0) top.fail(SceneErrc::missing_key, "rooms", "a scene needs at least one room");
  for (std::size_t i = 0; i < rooms.size(); ++i) {
    YamlMap r(source, rooms[i], indexed("rooms", i), scene_codes());
    Room room;
    room.id = r.text("id");
    room.floor = r.number("floor");
    room.ceiling = r.number("ceiling");
    if (room.ceiling <= room.floor) r.fail(SceneErrc::bad_value, "ceiling", "must be above the floor");
    const YAML::Node outline = r.node("outline");
    if (!outline.IsSequence()) r.fail(SceneErrc::bad_outline, "outline", "expected a list of [x, y] vertices");
    for (std::size_t k = 0; k < outline.size(); ++k) {
      const auto v = r.as_numbers(outline[k], r.path("outline") + "[" + std::to_string(k) + "]", 2, 2);
      room.outline.emplace_back(v[0], v[1]);
    }
    if (room.outline.size() < 3) r.fail(SceneErrc::bad_outline, "outline", "a room outline needs at least 3 vertices");
    if (!is_simple(room.outline)) {
      r.fail(SceneErrc::bad_outline, "outline", "polygon is not simple: two of its edges cross, touch or fold back");
    }
    if (signed_area(room.outline) <= 0) {
      r.fail(SceneErrc::bad_outline, "outline", "vertices run clockwise; room outlines must be counter-clockwise");
    }
    r.finish();
    lines.rooms.push_back(r.line());
    scene.rooms.push_back(std::move(room));
  }

  const YAML::Node openings = sequence(top, "openings", false);
  for (std::size_t i = 0; i < openings.size(); ++i) {
    YamlMap r(source, openings[i], indexed("openings", i), scene_codes());
    lines.openings.push_back(r.line());
    scene.openings.push_back(parse_opening(std::move(r)));
  }

  const YAML::Node columns = sequence(top, "columns", false);
  for (std::size_t i = 0; i < columns.size(); ++i) {
    YamlMap r(source, columns[i], indexed("columns", i), scene_codes());
    Column c;
    c.id = r.text("id");
    const std::string shape = r.text("shape");
    c.center = r.vec2("center");
    if (shape == "circle") {
      c.shape = Column::Shape::circle;
      c.radius = r.positive("radius");
    } else if (shape == "box") {
      c.shape = Column::Shape::box;
      c.size = r.vec2("size");
      if ((c.size.array() <= 0).any()) r.fail(SceneErrc::bad_value, "size", "sizes must be positive");
      c.yaw_deg = r.number("yaw_deg", 0.0);
    } else {
      r.fail(SceneErrc::bad_value, "shape", "expected circle or box, got '" + shape + "'");
    }
    r.finish();
    lines.columns.push_back(r.line());
    scene.columns.push_back(c);
  }

  if (top.has("catalog")) {
    const YAML::Node catalog = top.node("catalog");
    if (!catalog.IsMap()) top.fail(SceneErrc::bad_value, "catalog", "expected a mapping of model name to parameters");
    for (const auto& kv : catalog) {
      const std::string name = kv.first.Scalar();
      scene.catalog[name] = parse_model(YamlMap(source, kv.second, "catalog." + name, scene_codes()), name);
    }
  }

  const YAML::Node furniture = sequence(top, "furniture", false);
  for (std::size_t i = 0; i < furniture.size(); ++i) {
    YamlMap r(source, furniture[i], indexed("furniture", i), scene_codes());
    FurnitureItem item;
    item.fm_id = r.text("fm_id");
    item.model = r.text("model");
    item.room = r.text("room");
    const auto pose = r.numbers("pose", 3, 3);
    item.x = pose[0];
    item.y = pose[1];
    item.yaw_deg = pose[2];
    item.tag = r.text("tag");
    if (!std::regex_match(item.tag, std::regex("[0-9A-Fa-f]{8,64}"))) {
      r.fail(SceneErrc::bad_value, "tag", "expected 8 to 64 hexadecimal digits (an EPC or UID), got '" + item.tag + "'");
    }
    r.finish();
    lines.furniture.push_back(r.line());
    scene.furniture.push_back(item);
  }

  const YAML::Node clutter = sequence(top, "clutter", false);
  for (std::size_t i = 0; i < clutter.size(); ++i) {
    YamlMap r(source, clutter[i], indexed("clutter", i), scene_codes());
    lines.clutter.push_back(r.line());
    scene.clutter.push_back(parse_clutter(std::move(r)));
  }

  if (top.has("outdoor")) {
    YamlMap r(source, top.node("outdoor"), "outdoor", scene_codes());
    if (r.has("ground")) scene.outdoor.ground = r.number("ground");
    if (r.has("facades")) {
      const YAML::Node facades = r.node("facades");
      if (!facades.IsSequence()) r.fail(SceneErrc::bad_value, "facades", "expected a list");
      for (std::size_t i = 0; i < facades.size(); ++i) {
        YamlMap f(source, facades[i], indexed("outdoor.facades", i), scene_codes());
        Facade facade;
        facade.from = f.vec2("from");
        facade.to = f.vec2("to");
        facade.height = f.positive("height");
        if ((facade.to - facade.from).norm() <= 0) f.fail(SceneErrc::bad_value, "to", "a facade needs two distinct ends");
        f.finish();
        scene.outdoor.facades.push_back(facade);
      }
    }
    r.finish();
  }

  const YAML::Node stations = sequence(top, "stations", true);
  if (stations.size() == 0) top.fail(SceneErrc::missing_key, "stations", "the scan plan needs at least one station");
  for (std::size_t i = 0; i < stations.size(); ++i) {
    const auto v = top.as_numbers(stations[i], indexed("stations", i), 2, 3);
    Station s;
    s.x = v[0];
    s.y = v[1];
    if (v.size() > 2) s.yaw_deg = v[2];
    lines.stations.push_back(stations[i].Mark().line);
    scene.stations.push_back(s);
  }
  if (!has_start) scene.robot.start = {scene.stations.front().x, scene.stations.front().y, scene.stations.front().yaw_deg.value_or(0.0)};
  lines.robot_start = has_start ? root["robot"]["start"].Mark().line : -1;

  top.finish();
  return scene;
}

}  // namespace

const std::error_category& scene_category() noexcept {
  static const SceneCategory category;
  return category;
}

std::error_code make_error_code(SceneErrc e) noexcept { return {static_cast<int>(e), scene_category()}; }

Result<Scene> parse_scene(std::string_view yaml_text, const std::string& source) {
  try {
    SceneLines lines;
    Scene scene = parse(std::string(yaml_text), source, lines);
    validate_scene(scene, lines);
    return scene;
  } catch (const SceneException& e) {
    return Error{make_error_code(e.code), e.message};
  } catch (const YamlError& e) {
    return Error{e.code, e.message};
  } catch (const YAML::Exception& e) {
    return Error{make_error_code(SceneErrc::bad_value), where(source, e.mark.line) + ": " + e.msg};
  }
}

Result<Scene> load_scene(const std::filesystem::path& path) {
  auto text = read_text_file(path);
  if (!text) return Error{make_error_code(SceneErrc::not_found), text.error().message};
  return parse_scene(text.value(), path.string());
}

std::vector<std::filesystem::path> scene_search_path() {
  std::vector<std::filesystem::path> dirs;
  if (const char* env = std::getenv("TLSBIM_SCENE_PATH")) {
    std::stringstream ss(env);
    std::string item;
    while (std::getline(ss, item, ':')) {
      if (!item.empty()) dirs.emplace_back(item);
    }
  }
  if (std::string(TLSBIM_SCENE_DIR).size() > 0) dirs.emplace_back(TLSBIM_SCENE_DIR);
  return dirs;
}

Result<std::filesystem::path> find_scene(const std::string& name_or_path) {
  const std::filesystem::path as_path(name_or_path);
  if (as_path.extension() == ".yaml" || as_path.has_parent_path()) {
    if (std::filesystem::is_regular_file(as_path)) return as_path;
    return Error{make_error_code(SceneErrc::not_found), name_or_path + ": no such scene file"};
  }
  for (const auto& dir : scene_search_path()) {
    const auto candidate = dir / (name_or_path + ".yaml");
    if (std::filesystem::is_regular_file(candidate)) return candidate;
  }
  std::string known;
  for (const auto& p : list_scenes()) known += (known.empty() ? "" : ", ") + p.stem().string();
  return Error{make_error_code(SceneErrc::not_found),
               "no scene named '" + name_or_path + "' (built-in scenes: " + (known.empty() ? "none found" : known) +
                   "; or give a path to a .yaml file)"};
}

std::vector<std::filesystem::path> list_scenes() {
  std::vector<std::filesystem::path> found;
  std::set<std::string> names;
  for (const auto& dir : scene_search_path()) {
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
      if (entry.path().extension() == ".yaml" && names.insert(entry.path().stem().string()).second) {
        found.push_back(entry.path());
      }
    }
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.stem() < b.stem(); });
  return found;
}

}  // namespace tlsbim::sim

#include "tlsbim/processing/ifc_export.hpp"

#include "tlsbim/common/file_io.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <set>
#include <unordered_map>

namespace tlsbim::proc {
namespace {

// ---- STEP physical file (ISO 10303-21) values ----------------------------------------------

std::string real(double x) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, x, std::chars_format::general, 12);
  std::string s(buffer, end);
  for (char& c : s) if (c == 'e') c = 'E';
  // A STEP REAL always has a decimal point ("1." not "1", "1.E-05" not "1E-05").
  if (s.find('.') == std::string::npos) {
    const std::size_t e = s.find('E');
    s.insert(e == std::string::npos ? s.size() : e, ".");
  }
  return s;
}
std::string ref(int id) { return "#" + std::to_string(id); }
std::string opt_ref(int id) { return id > 0 ? ref(id) : "$"; }
std::string text(const std::string& s) { return "'" + step_string(s) + "'"; }
std::string enumeration(const char* value) { return std::string(".") + value + "."; }
std::string list(const std::vector<std::string>& items) {
  std::string s = "(";
  for (std::size_t i = 0; i < items.size(); ++i) s += (i ? "," : "") + items[i];
  return s + ")";
}
std::string refs(const std::vector<int>& ids) {
  std::vector<std::string> items;
  for (const int id : ids) items.push_back(ref(id));
  return list(items);
}

// Appends numbered instances; counts each entity type.
class StepFile {
 public:
  int add(const char* type, const std::vector<std::string>& attributes) {
    data_ += "#" + std::to_string(++last_) + "=" + type + list(attributes) + ";\n";
    ++counts_[type];
    return last_;
  }
  const std::string& data() const { return data_; }
  int count(const std::string& type) const { auto it = counts_.find(type); return it == counts_.end() ? 0 : it->second; }

 private:
  std::string data_;
  int last_ = 0;
  std::map<std::string, int> counts_;
};

bool finite(const Eigen::Vector2d& v) { return v.allFinite(); }
bool finite(double x) { return std::isfinite(x); }

const Wall* wall_by_id(const BuildingModel& m, const std::string& id, int* index = nullptr) {
  for (std::size_t i = 0; i < m.walls.size(); ++i) {
    if (m.walls[i].id == id) {
      if (index) *index = static_cast<int>(i);
      return &m.walls[i];
    }
  }
  return nullptr;
}
const Room* room_by_id(const BuildingModel& m, const std::string& id) {
  for (const auto& r : m.rooms) if (r.id == id) return &r;
  return nullptr;
}
// The floor's height under a wall face's middle (the origin of its v coordinate).
double floor_under(const BuildingModel& m, const Wall& w) {
  const Room* room = room_by_id(m, w.room);
  if (!room) return 0.0;
  const double z = z_on(room->floor_plane, 0.5 * (w.start + w.end));
  return std::isfinite(z) ? z : room->floor_z;
}
Eigen::Vector2d direction(const Wall& w) { return (w.end - w.start).normalized(); }

int find_root(std::vector<int>& parent, int i) {
  while (parent[static_cast<std::size_t>(i)] != i) i = parent[static_cast<std::size_t>(i)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
  return i;
}

// The wall's own frame: x along the reference face, y its left normal (z up), origin at the
// face's start on the wall's base; `behind` is the sign of y on the wall's body side.
struct WallFrame {
  Eigen::Vector2d origin, x, y;
  double behind = -1.0;
  double s(const Eigen::Vector2d& p) const { return (p - origin).dot(x); }
};
WallFrame frame_of(const BuildingModel& m, const PhysicalWall& pw) {
  const Wall& w = m.walls[static_cast<std::size_t>(pw.reference)];
  WallFrame f;
  f.origin = w.start;
  f.x = direction(w);
  f.y = Eigen::Vector2d(-f.x.y(), f.x.x());
  // The plane's normal points into the room, so the body lies on the other side.
  f.behind = f.y.dot(w.plane.head<2>()) >= 0.0 ? -1.0 : 1.0;
  return f;
}

}  // namespace

// ---- public helpers --------------------------------------------------------------------------

std::string step_string(const std::string& utf8) {
  std::vector<std::uint32_t> points;
  for (std::size_t i = 0; i < utf8.size();) {
    const auto b = static_cast<unsigned char>(utf8[i]);
    int extra = b < 0x80 ? 0 : (b >> 5) == 6 ? 1 : (b >> 4) == 14 ? 2 : (b >> 3) == 30 ? 3 : -1;
    std::uint32_t cp = extra == 0 ? b : extra == 1 ? (b & 0x1Fu) : extra == 2 ? (b & 0x0Fu) : (b & 0x07u);
    bool valid = extra >= 0 && i + static_cast<std::size_t>(extra) < utf8.size();
    for (int k = 1; valid && k <= extra; ++k) {
      const auto c = static_cast<unsigned char>(utf8[i + static_cast<std::size_t>(k)]);
      if ((c >> 6) != 2) valid = false;
      cp = (cp << 6) | (c & 0x3Fu);
    }
    if (valid && (cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))) valid = false;
    points.push_back(valid ? cp : 0xFFFDu);
    i += valid ? static_cast<std::size_t>(extra) + 1 : 1;
  }
  std::string out;
  static const char* hex = "0123456789ABCDEF";
  auto hex_digits = [&](std::uint32_t v, int n) {
    for (int k = n - 1; k >= 0; --k) out += hex[(v >> (4 * k)) & 0xF];
  };
  for (std::size_t i = 0; i < points.size();) {
    const std::uint32_t cp = points[i];
    if (cp >= 0x20 && cp <= 0x7E) {
      out += static_cast<char>(cp);
      if (cp == '\'' || cp == '\\') out += static_cast<char>(cp);
      ++i;
      continue;
    }
    // A run of code points outside printable ASCII: \X2\ (BMP, 4 hex digits each) or \X4\ (8).
    const bool wide = cp > 0xFFFF;
    out += wide ? "\\X4\\" : "\\X2\\";
    while (i < points.size() && !(points[i] >= 0x20 && points[i] <= 0x7E) && (points[i] > 0xFFFF) == wide) hex_digits(points[i++], wide ? 8 : 4);
    out += "\\X0\\";
  }
  return out;
}

std::string ifc_global_id(const std::string& key) {
  // Two FNV-1a hashes with different bases, each finished by splitmix64's mixer: 128 bits.
  auto hash = [&](std::uint64_t h) {
    for (const char c : key) h = (h ^ static_cast<unsigned char>(c)) * 0x100000001B3ull;
    h ^= h >> 30; h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 27; h *= 0x94D049BB133111EBull;
    return h ^ (h >> 31);
  };
  const std::uint64_t hi = hash(0xCBF29CE484222325ull), lo = hash(0x84222325CBF29CE4ull);
  static const char* alphabet = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";
  std::string id(22, '0');
  for (int i = 0; i < 22; ++i) {
    const int shift = 6 * (21 - i);  // the first character holds the top 2 bits
    const std::uint64_t v = shift >= 64 ? hi >> (shift - 64) : shift > 58 ? (lo >> shift) | (hi << (64 - shift)) : lo >> shift;
    id[static_cast<std::size_t>(i)] = alphabet[v & 63];
  }
  return id;
}

std::vector<PhysicalWall> physical_walls(const BuildingModel& m, const IfcExportConfig& config) {
  const int n = static_cast<int>(m.walls.size());
  std::vector<int> parent(static_cast<std::size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<double> thickness_sum(static_cast<std::size_t>(n), 0.0);
  std::vector<int> thickness_count(static_cast<std::size_t>(n), 0);
  for (const auto& v : m.volumetric_walls) {
    int a = -1, b = -1;
    if (!wall_by_id(m, v.face_a, &a) || !wall_by_id(m, v.face_b, &b)) continue;
    const int ra = find_root(parent, a), rb = find_root(parent, b);
    parent[static_cast<std::size_t>(rb)] = ra;
    if (std::isfinite(v.thickness) && v.thickness > 1e-3) {
      thickness_sum[static_cast<std::size_t>(a)] += v.thickness;
      ++thickness_count[static_cast<std::size_t>(a)];
    }
  }
  std::map<int, std::vector<int>> groups;
  for (int i = 0; i < n; ++i) {
    if (m.walls[static_cast<std::size_t>(i)].observed) groups[find_root(parent, i)].push_back(i);
  }
  std::vector<PhysicalWall> out;
  for (const auto& [root, faces] : groups) {
    PhysicalWall pw;
    pw.faces = faces;
    pw.reference = faces.front();
    for (const int f : faces) {
      if (m.walls[static_cast<std::size_t>(f)].width > m.walls[static_cast<std::size_t>(pw.reference)].width + 1e-9) pw.reference = f;
    }
    pw.id = m.walls[static_cast<std::size_t>(faces.front())].id;
    double sum = 0.0;
    int count = 0;
    for (const int f : faces) {
      sum += thickness_sum[static_cast<std::size_t>(f)];
      count += thickness_count[static_cast<std::size_t>(f)];
    }
    pw.measured = count > 0;
    pw.thickness = pw.measured ? sum / count : config.single_sided_wall_thickness;
    const Wall& ref_face = m.walls[static_cast<std::size_t>(pw.reference)];
    const Eigen::Vector2d x = direction(ref_face);
    pw.s0 = 1e300, pw.s1 = -1e300, pw.z0 = 1e300, pw.z1 = -1e300;
    for (const int f : faces) {
      const Wall& w = m.walls[static_cast<std::size_t>(f)];
      for (const auto& p : {w.start, w.end}) {
        const double s = (p - ref_face.start).dot(x);
        pw.s0 = std::min(pw.s0, s);
        pw.s1 = std::max(pw.s1, s);
      }
      const double base = floor_under(m, w);
      pw.z0 = std::min(pw.z0, base);
      pw.z1 = std::max(pw.z1, base + w.height);
    }
    out.push_back(pw);
  }
  return out;
}

// ---- the IFC4 instance graph -----------------------------------------------------------------

namespace {

class IfcWriter {
 public:
  IfcWriter(const BuildingModel& m, const IfcExportConfig& c) : m_(m), c_(c) {}

  Result<IfcExport> write(const std::vector<IfcFurnitureItem>& furniture) {
    if (!(c_.single_sided_wall_thickness > 0.0) || !(c_.slab_thickness > 0.0) || !(c_.opening_clearance >= 0.0)) {
      return make_error(Errc::invalid_argument, "IFC export: the default wall thickness, slab thickness and opening clearance must be positive");
    }
    header_geometry();
    const int storey = spatial_tree();
    std::vector<int> storey_elements;
    walls(storey_elements);
    openings(storey_elements);
    slabs_and_spaces(storey_elements);
    columns(storey_elements);
    std::map<std::string, std::vector<int>> in_space;
    furniture_items(furniture, in_space, storey_elements);
    if (!storey_elements.empty()) file_.add("IFCRELCONTAINEDINSPATIALSTRUCTURE", {gid("contains:level-0"), "$", text("level-0 elements"), "$", refs(storey_elements), ref(storey)});
    for (const auto& [room, items] : in_space) {
      file_.add("IFCRELCONTAINEDINSPATIALSTRUCTURE", {gid("contains:" + room), "$", text(room + " furniture"), "$", refs(items), ref(space_of_[room])});
    }
    space_boundaries();

    IfcExport out;
    out.step = "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('ViewDefinition [ReferenceView_V1.2]'),'2;1');\n"
               "FILE_NAME(" + text("model.ifc") + "," + text(c_.timestamp) + ",('tlsbim'),('tlsbim'),'tlsbim','tlsbim',$);\n"
               "FILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n" + file_.data() + "ENDSEC;\nEND-ISO-10303-21;\n";
    for (const char* type : {"IfcSpace", "IfcWall", "IfcVirtualElement", "IfcOpeningElement", "IfcDoor", "IfcWindow", "IfcSlab", "IfcColumn",
                             "IfcFurniture"}) {
      std::string upper = type;
      for (char& ch : upper) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      out.products[type] = file_.count(upper);
    }
    out.warnings = std::move(warnings_);
    return out;
  }

 private:
  std::string gid(const std::string& key) {
    std::string id = ifc_global_id(c_.project + "/" + c_.site + "/" + key);
    if (!used_ids_.insert(id).second) id = ifc_global_id(c_.project + "/" + c_.site + "/" + key + "#" + std::to_string(used_ids_.size()));
    used_ids_.insert(id);
    return text(id);
  }
  int point(const Eigen::Vector3d& p) { return file_.add("IFCCARTESIANPOINT", {list({real(p.x()), real(p.y()), real(p.z())})}); }
  int point(const Eigen::Vector2d& p) { return file_.add("IFCCARTESIANPOINT", {list({real(p.x()), real(p.y())})}); }
  int direction3(const Eigen::Vector3d& d) { return file_.add("IFCDIRECTION", {list({real(d.x()), real(d.y()), real(d.z())})}); }
  int direction2(const Eigen::Vector2d& d) { return file_.add("IFCDIRECTION", {list({real(d.x()), real(d.y())})}); }
  int placement(const Eigen::Vector3d& origin, const Eigen::Vector3d& z, const Eigen::Vector3d& x) {
    return file_.add("IFCAXIS2PLACEMENT3D", {ref(point(origin)), ref(direction3(z)), ref(direction3(x))});
  }
  int placement_at(const Eigen::Vector3d& origin) { return file_.add("IFCAXIS2PLACEMENT3D", {ref(point(origin)), ref(up_), ref(east_)}); }
  int local_placement(int relative_to, int axis_placement) {
    return file_.add("IFCLOCALPLACEMENT", {opt_ref(relative_to), ref(axis_placement)});
  }
  int shape(const std::vector<int>& items, const char* type) {
    const int rep = file_.add("IFCSHAPEREPRESENTATION", {ref(body_), text("Body"), text(type), refs(items)});
    return file_.add("IFCPRODUCTDEFINITIONSHAPE", {"$", "$", refs({rep})});
  }
  // An upright prism: `profile` in the plane z = z0 of the product's frame, `height` up.
  int extrusion(int profile, double z0, double height) {
    return file_.add("IFCEXTRUDEDAREASOLID", {ref(profile), ref(placement_at({0, 0, z0})), ref(up_), real(height)});
  }
  int rectangle(const Eigen::Vector2d& centre, const Eigen::Vector2d& x_axis, double x_dim, double y_dim) {
    const int position = file_.add("IFCAXIS2PLACEMENT2D", {ref(point(centre)), ref(direction2(x_axis))});
    return file_.add("IFCRECTANGLEPROFILEDEF", {enumeration("AREA"), "$", ref(position), real(x_dim), real(y_dim)});
  }
  int box(double x0, double x1, double y0, double y1, double z0, double z1) {
    return extrusion(rectangle({0.5 * (x0 + x1), 0.5 * (y0 + y1)}, {1, 0}, x1 - x0, y1 - y0), z0, z1 - z0);
  }
  int polygon(const std::vector<Eigen::Vector2d>& outline) {
    std::vector<int> points;
    for (const auto& p : outline) points.push_back(point(p));
    points.push_back(points.front());
    const int curve = file_.add("IFCPOLYLINE", {refs(points)});
    return file_.add("IFCARBITRARYCLOSEDPROFILEDEF", {enumeration("AREA"), "$", ref(curve)});
  }
  // GlobalId, OwnerHistory, Name, Description, ObjectType, ObjectPlacement, Representation, then `tail`.
  int product(const char* type, const std::string& key, const std::string& name, const std::string& description,
              int placement_id, int shape_id, std::vector<std::string> tail, const std::string& object_type = "") {
    std::vector<std::string> a = {gid(key), "$", text(name), description.empty() ? "$" : text(description),
                                  object_type.empty() ? "$" : text(object_type), opt_ref(placement_id), opt_ref(shape_id)};
    a.insert(a.end(), tail.begin(), tail.end());
    return file_.add(type, a);
  }
  void aggregate(const std::string& key, int whole, const std::vector<int>& parts) {
    file_.add("IFCRELAGGREGATES", {gid("aggregates:" + key), "$", "$", "$", ref(whole), refs(parts)});
  }
  void warn(std::string message) { warnings_.push_back(std::move(message)); }

  void header_geometry() {
    up_ = direction3({0, 0, 1});
    east_ = direction3({1, 0, 0});
    origin_ = file_.add("IFCAXIS2PLACEMENT3D", {ref(point(Eigen::Vector3d(0, 0, 0))), ref(up_), ref(east_)});
    const int north = direction2({0, 1});
    context_ = file_.add("IFCGEOMETRICREPRESENTATIONCONTEXT", {"$", text("Model"), "3", real(1e-5), ref(origin_), ref(north)});
    body_ = file_.add("IFCGEOMETRICREPRESENTATIONSUBCONTEXT", {text("Body"), text("Model"), "*", "*", "*", "*", ref(context_), "$", enumeration("MODEL_VIEW"), "$"});
  }

  int spatial_tree() {
    std::vector<int> units;
    for (const auto& [type, name] : std::vector<std::pair<const char*, const char*>>{
             {"LENGTHUNIT", "METRE"}, {"AREAUNIT", "SQUARE_METRE"}, {"VOLUMEUNIT", "CUBIC_METRE"}, {"PLANEANGLEUNIT", "RADIAN"}}) {
      units.push_back(file_.add("IFCSIUNIT", {"*", enumeration(type), "$", enumeration(name)}));
    }
    const int unit_assignment = file_.add("IFCUNITASSIGNMENT", {refs(units)});
    const int project = file_.add("IFCPROJECT", {gid("project"), "$", text(c_.project), "$", "$", "$", "$", refs({context_}), ref(unit_assignment)});
    const int site_placement = local_placement(0, origin_);
    const int site = product("IFCSITE", "site", c_.site, "", site_placement, 0, {"$", enumeration("ELEMENT"), "$", "$", "$", "$", "$"});
    const int building_placement = local_placement(site_placement, origin_);
    const int building = product("IFCBUILDING", "building", c_.site + " building", "", building_placement, 0, {"$", enumeration("ELEMENT"), "$", "$", "$"});
    storey_placement_ = local_placement(building_placement, origin_);
    double elevation = 0.0;
    if (!m_.rooms.empty()) {
      elevation = 1e300;
      for (const auto& r : m_.rooms) if (std::isfinite(r.floor_z)) elevation = std::min(elevation, r.floor_z);
      if (elevation > 1e299) elevation = 0.0;
    }
    storey_ = product("IFCBUILDINGSTOREY", "level-0", "level-0", "", storey_placement_, 0, {"$", enumeration("ELEMENT"), real(elevation)});
    aggregate("project", project, {site});
    aggregate("site", site, {building});
    aggregate("building", building, {storey_});
    return storey_;
  }

  void walls(std::vector<int>& contained) {
    walls_ = physical_walls(m_, c_);
    wall_entity_.assign(walls_.size(), 0);
    for (std::size_t g = 0; g < walls_.size(); ++g) {
      const PhysicalWall& pw = walls_[g];
      for (const int f : pw.faces) group_of_[m_.walls[static_cast<std::size_t>(f)].id] = static_cast<int>(g);
      const Wall& face = m_.walls[static_cast<std::size_t>(pw.reference)];
      const double length = pw.s1 - pw.s0, height = pw.z1 - pw.z0;
      if (!finite(face.start) || !finite(face.end) || !(face.width > 1e-6) || !finite(length) || !(length > 1e-6) || !finite(height) || !(height > 1e-6)) {
        warn("wall " + pw.id + " left out of the IFC: its length or height is not positive");
        continue;
      }
      if (!pw.measured && pw.faces.size() > 1) {
        warn("wall " + pw.id + ": the volumetric wall's thickness is not positive; written with the default " + real(pw.thickness) + " m");
      }
      const WallFrame f = frame_of(m_, pw);
      const int axes = placement({f.origin.x(), f.origin.y(), pw.z0}, {0, 0, 1}, {f.x.x(), f.x.y(), 0});
      const int wall_placement = local_placement(storey_placement_, axes);
      const double y0 = f.behind < 0 ? -pw.thickness : 0.0;
      const int body = shape({box(pw.s0, pw.s1, y0, y0 + pw.thickness, 0.0, height)}, "SweptSolid");
      std::string faces;
      for (const int k : pw.faces) faces += (faces.empty() ? "" : ", ") + m_.walls[static_cast<std::size_t>(k)].id;
      const std::string why = pw.measured ? "thickness " + real(pw.thickness) + " m measured between faces " + faces
                                          : "seen from one side (face " + faces + "): default thickness " + real(pw.thickness) + " m";
      wall_entity_[g] = product("IFCWALL", "wall:" + pw.id, pw.id, why, wall_placement, body, {"$", enumeration("STANDARD")});
      wall_placement_[g] = wall_placement;
      contained.push_back(wall_entity_[g]);
    }
    // Where the data ends the room's outline is closed by a line no surface backs: a virtual
    // boundary (IFC4's IfcVirtualElement), placed on that line, with no body.
    for (const Wall& w : m_.walls) {
      if (w.observed || !finite(w.start) || !finite(w.end) || !(w.width > 1e-6)) continue;
      const Eigen::Vector2d x = direction(w);
      const int axes = placement({w.start.x(), w.start.y(), floor_under(m_, w)}, {0, 0, 1}, {x.x(), x.y(), 0});
      // Its line in its own frame, as an 'Axis' curve: where the outline was closed.
      const int line = file_.add("IFCPOLYLINE", {refs({point(Eigen::Vector2d(0, 0)), point(Eigen::Vector2d(w.width, 0))})});
      const int axis = file_.add("IFCSHAPEREPRESENTATION", {ref(context_), text("Axis"), text("Curve2D"), refs({line})});
      const int shape_id = file_.add("IFCPRODUCTDEFINITIONSHAPE", {"$", "$", refs({axis})});
      const int entity = product("IFCVIRTUALELEMENT", "virtual:" + w.id, w.id,
                                 "unobserved boundary: no surface backs this stretch of the room's outline (the data ends here)",
                                 local_placement(storey_placement_, axes), shape_id, {"$"});
      virtual_of_[w.id] = entity;
      contained.push_back(entity);
    }
  }

  void openings(std::vector<int>& contained) {
    for (const auto& o : m_.openings) {
      int face_index = -1;
      const Wall* face = wall_by_id(m_, o.wall, &face_index);
      const auto group = group_of_.find(o.wall);
      if (!face || group == group_of_.end() || !wall_entity_[static_cast<std::size_t>(group->second)]) {
        warn("opening " + o.id + " left out of the IFC: its wall " + o.wall + " is not in it");
        continue;
      }
      const std::size_t g = static_cast<std::size_t>(group->second);
      const PhysicalWall& pw = walls_[g];
      const WallFrame f = frame_of(m_, pw);
      const Eigen::Vector2d d = direction(*face);
      const double sa = f.s(face->start + d * o.u0), sb = f.s(face->start + d * o.u1);
      double s0 = std::min(sa, sb), s1 = std::max(sa, sb);
      const double base = floor_under(m_, *face) - pw.z0;
      double z0 = base + o.v0, z1 = base + o.v1;
      if (!(std::isfinite(s0) && std::isfinite(s1) && std::isfinite(z0) && std::isfinite(z1)) || s1 - s0 < 1e-3 || z1 - z0 < 1e-3) {
        warn("opening " + o.id + " left out of the IFC: its rectangle is empty or not finite");
        continue;
      }
      const double height = pw.z1 - pw.z0;
      const double outside = std::max({pw.s0 - s0, s1 - pw.s1, -z0, z1 - height});
      if (outside > 0.0) {
        s0 = std::max(s0, pw.s0), s1 = std::min(s1, pw.s1), z0 = std::max(z0, 0.0), z1 = std::min(z1, height);
        if (s1 - s0 < 1e-3 || z1 - z0 < 1e-3) {
          warn("opening " + o.id + " left out of the IFC: it lies outside its wall " + pw.id);
          continue;
        }
        // A door's threshold a millimetre below the floor is measurement, not news.
        if (outside > c_.opening_clearance) warn("opening " + o.id + " clipped to its wall " + pw.id + " (it reached " + real(outside) + " m past it)");
      }
      const double t = pw.thickness, c = c_.opening_clearance;
      const double y_room = 0.0, y_far = f.behind * t;
      const double ya = std::min(y_room, y_far) - c, yb = std::max(y_room, y_far) + c;
      // A void reaching the floor is cut a clearance lower, so no sliver of wall is left under it.
      const double void_z0 = z0 < c ? -c : z0;
      const int opening_placement = local_placement(wall_placement_[g], origin_);
      const int void_shape = shape({box(s0, s1, ya, yb, void_z0, z1)}, "SweptSolid");
      const char* kind = to_string(o.type);
      const int opening = product("IFCOPENINGELEMENT", "opening:" + o.id, o.id, std::string(kind) + " in " + pw.id, opening_placement, void_shape, {"$", enumeration("OPENING")});
      file_.add("IFCRELVOIDSELEMENT", {gid("voids:" + o.id), "$", "$", "$", ref(wall_entity_[g]), ref(opening)});
      if (o.type == Opening::Type::passage) continue;  // nothing fills a passage
      // The leaf or pane in the wall's middle, as thin as such a panel is.
      const double panel = o.type == Opening::Type::door ? 0.04 : 0.02;
      const double ym = f.behind * 0.5 * t;
      const int fill_placement = local_placement(opening_placement, origin_);
      const int fill_shape = shape({box(s0, s1, ym - 0.5 * panel, ym + 0.5 * panel, z0, z1)}, "SweptSolid");
      const double width = s1 - s0, tall = z1 - z0;
      std::string description = std::string(o.molding ? "framed by a molding" : "recess");
      if (o.type == Opening::Type::door) description += std::string(", ") + to_string(o.state);
      int filling;
      if (o.type == Opening::Type::door) {
        filling = product("IFCDOOR", "door:" + o.id, o.id, description, fill_placement, fill_shape,
                          {"$", real(tall), real(width), enumeration("DOOR"), enumeration("NOTDEFINED"), "$"});
        doors_[o.id] = filling;
      } else {
        filling = product("IFCWINDOW", "window:" + o.id, o.id, description, fill_placement, fill_shape,
                          {"$", real(tall), real(width), enumeration("WINDOW"), enumeration("NOTDEFINED"), "$"});
      }
      file_.add("IFCRELFILLSELEMENT", {gid("fills:" + o.id), "$", "$", "$", ref(opening), ref(filling)});
      contained.push_back(filling);
    }
  }

  static bool valid_outline(const Room& r) {
    if (r.outline.size() < 3) return false;
    double area2 = 0.0;
    for (std::size_t i = 0; i < r.outline.size(); ++i) {
      const auto& a = r.outline[i];
      const auto& b = r.outline[(i + 1) % r.outline.size()];
      if (!a.allFinite()) return false;
      area2 += a.x() * b.y() - b.x() * a.y();
    }
    return std::abs(area2) > 1e-6;
  }

  void slabs_and_spaces(std::vector<int>& contained) {
    std::vector<int> spaces;
    for (const auto& r : m_.rooms) {
      if (!valid_outline(r) || !std::isfinite(r.floor_z)) {
        warn(r.id + " left out of the IFC: its outline is not a polygon with an area or its floor is unknown");
        continue;
      }
      const int placement_id = local_placement(storey_placement_, origin_);
      const int floor = product("IFCSLAB", "floor:" + r.id, r.id + " floor", "floor slab, default thickness " + real(c_.slab_thickness) + " m",
                                placement_id, shape({extrusion(polygon(r.outline), r.floor_z - c_.slab_thickness, c_.slab_thickness)}, "SweptSolid"),
                                {"$", enumeration("FLOOR")});
      contained.push_back(floor);
      slab_of_[r.id + "/floor"] = floor;
      const bool has_ceiling = std::isfinite(r.ceiling_z) && r.ceiling_z > r.floor_z + 1e-3;
      if (has_ceiling) {
        const int ceiling = product("IFCSLAB", "ceiling:" + r.id, r.id + " ceiling", "ceiling slab, default thickness " + real(c_.slab_thickness) + " m",
                                    local_placement(storey_placement_, origin_),
                                    shape({extrusion(polygon(r.outline), r.ceiling_z, c_.slab_thickness)}, "SweptSolid"), {"$", enumeration("ROOF")});
        contained.push_back(ceiling);
        slab_of_[r.id + "/ceiling"] = ceiling;
      } else {
        warn(r.id + " has no ceiling above its floor: no ceiling slab, and its space has no volume");
      }
      const int body = has_ceiling ? shape({extrusion(polygon(r.outline), r.floor_z, r.ceiling_z - r.floor_z)}, "SweptSolid") : 0;
      const int space = product("IFCSPACE", "space:" + r.id, r.id, "", local_placement(storey_placement_, origin_), body,
                                {"$", enumeration("ELEMENT"), enumeration("INTERNAL"), "$"});
      space_of_[r.id] = space;
      spaces.push_back(space);
    }
    if (!spaces.empty()) aggregate("level-0", storey_, spaces);
  }

  void columns(std::vector<int>& contained) {
    for (const auto& col : m_.columns) {
      const double height = col.z1 - col.z0;
      const bool sized = col.shape == Column::Shape::circle ? col.radius > 1e-4 : (col.size.x() > 1e-4 && col.size.y() > 1e-4);
      if (!finite(col.center) || !std::isfinite(height) || !(height > 1e-3) || !sized) {
        warn("column " + col.id + " left out of the IFC: its size or height is not positive");
        continue;
      }
      int profile;
      if (col.shape == Column::Shape::circle) {
        const int position = file_.add("IFCAXIS2PLACEMENT2D", {ref(point(col.center)), "$"});
        profile = file_.add("IFCCIRCLEPROFILEDEF", {enumeration("AREA"), "$", ref(position), real(col.radius)});
      } else {
        profile = rectangle(col.center, {std::cos(col.yaw), std::sin(col.yaw)}, col.size.x(), col.size.y());
      }
      contained.push_back(product("IFCCOLUMN", "column:" + col.id, col.id, col.shape == Column::Shape::circle ? "circular" : "rectangular",
                                  local_placement(storey_placement_, origin_), shape({extrusion(profile, col.z0, height)}, "SweptSolid"),
                                  {"$", enumeration("COLUMN")}));
    }
  }

  void furniture_items(const std::vector<IfcFurnitureItem>& items, std::map<std::string, std::vector<int>>& in_space, std::vector<int>& contained) {
    for (const auto& item : items) {
      const Eigen::Matrix3d R = item.T_world_item.rotation();
      if (item.mesh.empty() || !item.T_world_item.matrix().allFinite()) {
        warn("furniture " + item.fm_id + " left out of the IFC: no mesh of its model " + item.model + ", or its pose is not finite");
        continue;
      }
      std::vector<std::string> coordinates, triangles;
      for (const auto& v : item.mesh.vertices) coordinates.push_back(list({real(v.x()), real(v.y()), real(v.z())}));
      for (const auto& t : item.mesh.triangles) triangles.push_back(list({std::to_string(t.x() + 1), std::to_string(t.y() + 1), std::to_string(t.z() + 1)}));
      const int points = file_.add("IFCCARTESIANPOINTLIST3D", {list(coordinates)});
      const int faces = file_.add("IFCTRIANGULATEDFACESET", {ref(points), "$", "$", list(triangles), "$"});
      const int axes = placement(item.T_world_item.translation(), R.col(2), R.col(0));
      const auto space = space_of_.find(item.room);
      const int placement_id = local_placement(storey_placement_, axes);
      const char* type = item.cls == "table" ? "TABLE" : item.cls == "chair" ? "CHAIR" : "USERDEFINED";
      const int element = product("IFCFURNITURE", "furniture:" + item.fm_id, item.fm_id, item.model, placement_id, shape({faces}, "Tessellation"),
                                  {text(item.tag), enumeration(type)}, item.cls);
      std::vector<int> properties = {
          file_.add("IFCPROPERTYSINGLEVALUE", {text("FMId"), "$", "IFCIDENTIFIER(" + text(item.fm_id) + ")", "$"}),
          file_.add("IFCPROPERTYSINGLEVALUE", {text("RFIDTag"), "$", "IFCIDENTIFIER(" + text(item.tag) + ")", "$"}),
          file_.add("IFCPROPERTYSINGLEVALUE", {text("Model"), "$", "IFCLABEL(" + text(item.model) + ")", "$"}),
          file_.add("IFCPROPERTYSINGLEVALUE", {text("FitDistance"), "$", "IFCLENGTHMEASURE(" + real(item.d_cm / 100.0) + ")", "$"}),
          file_.add("IFCPROPERTYSINGLEVALUE", {text("VisibleSurfaceShare"), "$", "IFCPOSITIVERATIOMEASURE(" + real(std::max(item.p_pct, 0.0) / 100.0) + ")", "$"}),
          file_.add("IFCPROPERTYSINGLEVALUE", {text("FitScore"), "$", "IFCREAL(" + real(item.score) + ")", "$"})};
      const int pset = file_.add("IFCPROPERTYSET", {gid("pset:" + item.fm_id), "$", text("Tlsbim_FurnitureRecord"), "$", refs(properties)});
      file_.add("IFCRELDEFINESBYPROPERTIES", {gid("defines:" + item.fm_id), "$", "$", "$", refs({element}), ref(pset)});
      if (space != space_of_.end()) in_space[item.room].push_back(element);
      else contained.push_back(element);
    }
  }

  void space_boundaries() {
    for (const auto& r : m_.rooms) {
      const auto space = space_of_.find(r.id);
      if (space == space_of_.end()) continue;
      auto boundary = [&](const std::string& key, int element, const char* side, const char* kind = "PHYSICAL") {
        file_.add("IFCRELSPACEBOUNDARY", {gid("boundary:" + r.id + ":" + key), "$", "$", "$", ref(space->second), ref(element), "$",
                                          enumeration(kind), enumeration(side)});
      };
      std::set<int> done;
      for (const int k : r.walls) {
        const auto unobserved = virtual_of_.find(m_.walls[static_cast<std::size_t>(k)].id);
        if (unobserved != virtual_of_.end()) boundary(unobserved->first, unobserved->second, "NOTDEFINED", "VIRTUAL");
        const auto group = group_of_.find(m_.walls[static_cast<std::size_t>(k)].id);
        if (group == group_of_.end() || !wall_entity_[static_cast<std::size_t>(group->second)] || !done.insert(group->second).second) continue;
        std::set<std::string> rooms;
        for (const int f : walls_[static_cast<std::size_t>(group->second)].faces) rooms.insert(m_.walls[static_cast<std::size_t>(f)].room);
        boundary(m_.walls[static_cast<std::size_t>(k)].id, wall_entity_[static_cast<std::size_t>(group->second)], rooms.size() > 1 ? "INTERNAL" : "EXTERNAL");
      }
      for (const char* slab : {"floor", "ceiling"}) {
        const auto it = slab_of_.find(r.id + "/" + slab);
        if (it != slab_of_.end()) boundary(slab, it->second, "NOTDEFINED");
      }
      for (const auto& o : m_.openings) {
        const auto door = doors_.find(o.id);
        if (door != doors_.end() && std::find(o.rooms.begin(), o.rooms.end(), r.id) != o.rooms.end()) {
          boundary(o.id, door->second, o.rooms.size() > 1 ? "INTERNAL" : "EXTERNAL");
        }
      }
    }
  }

  const BuildingModel& m_;
  const IfcExportConfig& c_;
  StepFile file_;
  std::set<std::string> used_ids_;
  std::vector<std::string> warnings_;
  int up_ = 0, east_ = 0, origin_ = 0, context_ = 0, body_ = 0, storey_placement_ = 0, storey_ = 0;
  std::vector<PhysicalWall> walls_;
  std::vector<int> wall_entity_;
  std::map<std::size_t, int> wall_placement_;
  std::unordered_map<std::string, int> group_of_, space_of_, slab_of_, doors_, virtual_of_;
};

}  // namespace

Result<IfcExport> to_ifc(const BuildingModel& model, const std::vector<IfcFurnitureItem>& furniture, const IfcExportConfig& config) {
  return IfcWriter(model, config).write(furniture);
}

Result<IfcExport> write_ifc(const std::filesystem::path& path, const BuildingModel& model, const std::vector<IfcFurnitureItem>& furniture,
                            const IfcExportConfig& config) {
  auto ifc = to_ifc(model, furniture, config);
  if (!ifc) return ifc.error();
  if (Status st = write_file_atomically(path, ifc->step); !st) return st.error();
  return ifc;
}

}  // namespace tlsbim::proc

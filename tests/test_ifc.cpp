// model.ifc (issue 14): the STEP encodings byte for byte, stable GlobalIds, and models written
// for the test (two rooms joined by a volumetric wall with a door, a window, both column shapes,
// a table) read back by web-ifc and IFC++; bad input still gives a file both readers take.
#include <gtest/gtest.h>

#include <set>

#include "ifc_readers.hpp"
#include "tlsbim/processing/ifc_export.hpp"
#include "tlsbim/processing/model_io.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("tlsbim-test-ifc-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A rectangular room [x0, x1] x [y0, y1], its walls counter-clockwise with normals inward.
void add_room(proc::BuildingModel& m, const std::string& id, double x0, double y0, double x1, double y1, double floor, double ceiling) {
  proc::Room room;
  room.id = id;
  room.floor_z = floor;
  room.ceiling_z = ceiling;
  room.floor_plane = {0, 0, 1, -floor};
  room.ceiling_plane = {0, 0, -1, ceiling};
  room.outline = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  room.area = (x1 - x0) * (y1 - y0);
  for (std::size_t i = 0; i < 4; ++i) {
    proc::Wall w;
    w.id = id + "/w" + std::to_string(i);
    w.room = id;
    w.start = room.outline[i];
    w.end = room.outline[(i + 1) % 4];
    const Eigen::Vector2d d = (w.end - w.start).normalized(), n(-d.y(), d.x());
    w.plane = {n.x(), n.y(), 0, -n.dot(w.start)};
    w.width = (w.end - w.start).norm();
    w.height = ceiling - floor;
    room.walls.push_back(static_cast<int>(m.walls.size()));
    m.walls.push_back(w);
  }
  m.rooms.push_back(room);
}

proc::Opening opening(const std::string& id, const std::string& wall, proc::Opening::Type type, double u0, double u1, double v0, double v1) {
  proc::Opening o;
  o.id = id;
  o.wall = wall;
  o.faces = {wall};
  o.type = type;
  o.u0 = u0, o.u1 = u1, o.v0 = v0, o.v1 = v1;
  if (type == proc::Opening::Type::door) o.state = proc::Opening::State::closed;
  return o;
}

// Room A [0, 4] x [0, 3] and room B [4.2, 7] x [0, 3]: A's east face and B's west face are one
// 0.2 m wall with a door; a window in A's south wall; a circular and a box column; a table.
proc::BuildingModel two_rooms() {
  proc::BuildingModel m;
  add_room(m, "room-1", 0, 0, 4, 3, 0.0, 2.7);
  add_room(m, "room-2", 4.2, 0, 7, 3, 0.02, 2.62);
  m.volumetric_walls.push_back({"vw-1", "room-1/w1", "room-2/w3", 0.2, 3.0});
  auto door = opening("o1", "room-1/w1", proc::Opening::Type::door, 1.0, 1.9, 0.0, 2.05);
  door.faces = {"room-1/w1", "room-2/w3"};
  door.rooms = {"room-1", "room-2"};
  m.openings.push_back(door);
  m.openings.push_back(opening("o2", "room-1/w0", proc::Opening::Type::window, 1.2, 2.4, 0.9, 2.1));
  proc::Column round;
  round.id = "room-1/k1", round.room = "room-1", round.center = {2.0, 1.5}, round.radius = 0.15, round.z0 = 0.0, round.z1 = 2.7;
  proc::Column square;
  square.id = "room-2/k1", square.room = "room-2", square.shape = proc::Column::Shape::box, square.center = {5.5, 1.5};
  square.size = {0.3, 0.4}, square.yaw = 0.3, square.z0 = 0.02, square.z1 = 2.62;
  m.columns = {round, square};
  m.rooms[0].columns = {0};
  m.rooms[1].columns = {1};
  return m;
}

std::vector<proc::IfcFurnitureItem> a_table() {
  proc::IfcFurnitureItem table;
  table.fm_id = "F-001", table.tag = "E2801160600002054A3B8C01", table.cls = "table", table.model = "table-120x80", table.room = "room-1";
  table.T_world_item = Eigen::Translation3d(1.0, 2.0, 0.0) * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ());
  table.mesh = make_box({-0.6f, -0.4f, 0.70f}, {0.6f, 0.4f, 0.74f}, 0);
  table.d_cm = 0.4, table.p_pct = 93.0, table.score = 0.9;
  return {table};
}

TEST(StepEncoding, StringsAreEscapedByteForByte) {
  EXPECT_EQ(proc::step_string("wall w1"), "wall w1");
  EXPECT_EQ(proc::step_string("O'Brien's \\ room"), "O''Brien''s \\\\ room");
  EXPECT_EQ(proc::step_string("B\xC3\xBCro"), "B\\X2\\00FC\\X0\\ro");                       // ü
  EXPECT_EQ(proc::step_string("\xE2\x98\x95\xE2\x82\xAC"), "\\X2\\261520AC\\X0\\");            // one run: coffee, euro
  EXPECT_EQ(proc::step_string("\xF0\x9F\x98\x80"), "\\X4\\0001F600\\X0\\");                 // beyond the BMP
  EXPECT_EQ(proc::step_string("a\xFF" "b"), "a\\X2\\FFFD\\X0\\b");                           // invalid UTF-8
  EXPECT_EQ(proc::step_string("line\nbreak"), "line\\X2\\000A\\X0\\break");
}

TEST(StepEncoding, GlobalIdsAreStableValidAndDistinct) {
  const std::string alphabet = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";
  std::set<std::string> seen;
  for (int i = 0; i < 5000; ++i) {
    const std::string id = proc::ifc_global_id("wall:room-1/w" + std::to_string(i));
    ASSERT_EQ(id.size(), 22u);
    EXPECT_LE(id[0], '3') << id;  // 128 bits: the first character holds two
    for (const char c : id) EXPECT_NE(alphabet.find(c), std::string::npos) << id;
    EXPECT_TRUE(seen.insert(id).second) << id;
  }
  EXPECT_EQ(proc::ifc_global_id("space:room-1"), proc::ifc_global_id("space:room-1"));
}

TEST(IfcExport, PhysicalWallsJoinTheFacesOfAVolumetricWall) {
  const auto walls = proc::physical_walls(two_rooms());
  ASSERT_EQ(walls.size(), 7u);  // 8 faces, one pair joined
  int measured = 0;
  for (const auto& w : walls) {
    if (!w.measured) {
      EXPECT_DOUBLE_EQ(w.thickness, 0.10) << w.id;
      continue;
    }
    ++measured;
    EXPECT_EQ(w.faces.size(), 2u);
    EXPECT_DOUBLE_EQ(w.thickness, 0.2);
    EXPECT_NEAR(w.s1 - w.s0, 3.0, 1e-12);
    EXPECT_NEAR(w.z0, 0.0, 1e-12);   // the lower floor
    EXPECT_NEAR(w.z1, 2.7, 1e-12);   // the higher ceiling
  }
  EXPECT_EQ(measured, 1);
}

TEST(IfcExport, TwoRoomsAreReadBackByWebIfcAndIfcpp) {
  const fs::path dir = temp_dir("two-rooms");
  const proc::BuildingModel m = two_rooms();
  test::expect_ifc_read_back(m, a_table(), dir / "model.ifc");
  const std::string step = test::slurp(dir / "model.ifc");
  // The table's property set carries its FM record and fit.
  EXPECT_NE(step.find("IFCPROPERTYSINGLEVALUE('FMId',$,IFCIDENTIFIER('F-001'),$)"), std::string::npos);
  EXPECT_NE(step.find("IFCPROPERTYSINGLEVALUE('RFIDTag',$,IFCIDENTIFIER('E2801160600002054A3B8C01'),$)"), std::string::npos);
  EXPECT_NE(step.find("IFCDOOR("), std::string::npos);
  // The shared wall bounds both spaces (internal), the outer walls one each (external).
  std::size_t internal = 0, external = 0;
  for (std::size_t at = step.find("IFCRELSPACEBOUNDARY("); at != std::string::npos; at = step.find("IFCRELSPACEBOUNDARY(", at + 1)) {
    const std::string line = step.substr(at, step.find('\n', at) - at);
    internal += line.find(".INTERNAL.") != std::string::npos;
    external += line.find(".EXTERNAL.") != std::string::npos;
  }
  EXPECT_EQ(internal, 2u + 2u);  // the shared wall and the door, from each room
  EXPECT_EQ(external, 6u);
}

// Where the scans end (room-2's east side never seen), the outline is closed by a line no
// surface backs: an IfcVirtualElement with a virtual space boundary, not an IfcWall.
TEST(IfcExport, AnUnobservedBoundaryIsAVirtualElementNotAWall) {
  const fs::path dir = temp_dir("unobserved");
  proc::BuildingModel m = two_rooms();
  m.walls[5].observed = false;  // room-2/w1
  ASSERT_EQ(m.walls[5].id, "room-2/w1");
  test::expect_ifc_read_back(m, a_table(), dir / "model.ifc");
  auto written = proc::to_ifc(m, a_table());
  ASSERT_TRUE(written.ok());
  EXPECT_EQ(written->products.at("IfcWall"), 6);  // 8 faces, 2 of them one volumetric wall, 1 unobserved
  EXPECT_EQ(written->products.at("IfcVirtualElement"), 1);
  const std::string& step = written->step;
  const auto lines_with = [&](const std::string& entity, const std::string& word) {
    std::size_t n = 0;
    for (std::size_t at = step.find(entity + "("); at != std::string::npos; at = step.find(entity + "(", at + 1)) {
      n += step.substr(at, step.find('\n', at) - at).find(word) != std::string::npos;
    }
    return n;
  };
  EXPECT_EQ(lines_with("IFCRELSPACEBOUNDARY", ".VIRTUAL."), 1u);
  EXPECT_EQ(lines_with("IFCVIRTUALELEMENT", "'room-2/w1'"), 1u);
  EXPECT_EQ(lines_with("IFCWALL", "'room-2/w1'"), 0u) << "the unobserved line became a wall";
  // model.json keeps it so (tlsbim export --ifc reads the model back).
  ASSERT_TRUE(proc::write_model_json(dir / "model.json", m).ok());
  auto back = proc::read_model_json(dir / "model.json");
  ASSERT_TRUE(back.ok()) << back.error().message;
  for (std::size_t k = 0; k < m.walls.size(); ++k) EXPECT_EQ(back->walls[k].observed, m.walls[k].observed) << m.walls[k].id;
}

TEST(IfcExport, TheSameModelGivesTheSameFile) {
  const proc::BuildingModel m = two_rooms();
  auto a = proc::to_ifc(m, a_table());
  auto b = proc::to_ifc(m, a_table());
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->step, b->step);
  proc::IfcExportConfig other;
  other.site = "another site";
  auto c = proc::to_ifc(m, a_table(), other);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(a->step, c->step);  // GlobalIds are per site
}

TEST(IfcExportBadInput, AModelWithoutWallsIsStillAValidFile) {
  const fs::path dir = temp_dir("empty");
  test::expect_ifc_read_back(proc::BuildingModel{}, {}, dir / "model.ifc");
  proc::BuildingModel rooms_only = two_rooms();
  rooms_only.walls.clear(), rooms_only.volumetric_walls.clear(), rooms_only.openings.clear();
  for (auto& r : rooms_only.rooms) r.walls.clear();
  test::expect_ifc_read_back(rooms_only, {}, dir / "rooms-only.ifc");
}

TEST(IfcExportBadInput, AZeroThicknessWallGetsTheDefaultAndAWarning) {
  const fs::path dir = temp_dir("zero-thickness");
  proc::BuildingModel m = two_rooms();
  m.volumetric_walls[0].thickness = 0.0;
  auto ifc = proc::to_ifc(m, {});
  ASSERT_TRUE(ifc.ok());
  bool warned = false;
  for (const auto& w : ifc->warnings) warned |= w.find("room-1/w") != std::string::npos && w.find("default") != std::string::npos;
  EXPECT_TRUE(warned);
  test::expect_ifc_read_back(m, {}, dir / "model.ifc");
}

TEST(IfcExportBadInput, NonAsciiNamesSurviveBothReaders) {
  const fs::path dir = temp_dir("names");
  proc::IfcExportConfig config;
  config.project = "Vermessung Büro ☕ O'Neil";
  config.site = "Straße 5 \\ Hof";
  proc::BuildingModel m = two_rooms();
  auto table = a_table();
  table[0].fm_id = "Tisch-Ä1";
  test::expect_ifc_read_back(m, table, dir / "model.ifc", config);
  const test::WebIfcRead web = test::read_with_web_ifc(dir / "model.ifc");
  bool found = false;
  for (const auto& p : web.products) found |= p.type == "IFCFURNITURE" && p.name == "Tisch-Ä1";
  EXPECT_TRUE(found) << "web-ifc did not decode the furniture's name";
}

TEST(IfcExportBadInput, ARoomWithoutACeilingHasNoCeilingSlab) {
  const fs::path dir = temp_dir("no-ceiling");
  proc::BuildingModel m = two_rooms();
  m.rooms[1].ceiling_z = m.rooms[1].floor_z;  // no ceiling was found
  auto ifc = proc::to_ifc(m, {});
  ASSERT_TRUE(ifc.ok());
  EXPECT_EQ(ifc->products.at("IfcSlab"), 3);
  test::expect_ifc_read_back(m, {}, dir / "model.ifc");
}

TEST(IfcExportBadInput, NonFiniteGeometryIsLeftOutWithAWarning) {
  proc::BuildingModel m = two_rooms();
  m.columns[0].radius = std::nan("");
  m.openings[1].u1 = m.openings[1].u0;  // an empty rectangle
  auto ifc = proc::to_ifc(m, {});
  ASSERT_TRUE(ifc.ok());
  EXPECT_EQ(ifc->products.at("IfcColumn"), 1);
  EXPECT_EQ(ifc->products.at("IfcOpeningElement"), 1);
  EXPECT_EQ(ifc->warnings.size(), 2u);
  proc::IfcExportConfig bad;
  bad.slab_thickness = 0.0;
  EXPECT_FALSE(proc::to_ifc(m, {}, bad).ok());
}

}  // namespace
}  // namespace tlsbim

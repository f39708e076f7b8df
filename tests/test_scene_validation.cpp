// Every class of bad scene file is rejected with one error naming file, line, key and reason.
#include <gtest/gtest.h>

#include <string>

#include "tlsbim/scene/scene_loader.hpp"

namespace tlsbim::sim {
namespace {

const std::string kBase = R"(scene: two-rooms
description: Two rooms and a door
seed: 7
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - id: living
    floor: 0.0
    ceiling: 2.60
    outline: [[0,0], [5.0,0], [5.0,4.0], [0,4.0]]
  - id: kitchen
    floor: 0.0
    ceiling: 2.60
    outline: [[5.15,0], [8.0,0], [8.0,4.0], [5.15,4.0]]
openings:
  - id: D1
    type: door
    room: living
    edge: 1
    offset: 1.20
    width: 0.82
    height: 2.03
    state: open
    leaf_angle_deg: 75
    molding: {width: 0.07, depth: 0.015, sides: room}
  - id: W1
    type: window
    room: living
    edge: 0
    offset: 1.50
    width: 1.40
    height: 1.20
    sill: 0.90
    recess: 0.10
    glass: true
columns:
  - {id: K1, shape: circle, center: [2.5, 2.0], radius: 0.15}
furniture:
  - {fm_id: T1, model: table-120x80, room: living, pose: [1.2, 3.0, 0], tag: E28011700000020A1B2C3D41}
  - {fm_id: WR1, model: wardrobe-100, room: kitchen, pose: [7.65, 3.45, 90], tag: E28011700000020A1B2C3D43}
clutter:
  - {type: box, room: living, center: [4.0, 0.6, 0.40], size: [1.4, 0.8, 0.80], yaw_deg: 0}
  - {type: curtain, opening: W1, cover: 0.35}
stations:
  - [2.5, 1.6]
  - [6.5, 1.6]
)";

std::string with(const std::string& from, const std::string& to) {
  const auto at = kBase.find(from);
  EXPECT_NE(at, std::string::npos) << "test bug: '" << from << "' is not in the base scene";
  std::string s = kBase;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

TEST(SceneValidation, BaseSceneIsValid) {
  auto scene = parse_scene(kBase, "two-rooms.yaml");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  EXPECT_EQ(scene->rooms.size(), 2u);
  EXPECT_EQ(scene->openings.size(), 2u);
  EXPECT_EQ(scene->furniture.size(), 2u);
  EXPECT_EQ(scene->stations.size(), 2u);
  EXPECT_DOUBLE_EQ(scene->scanner.horizontal_step_deg, 0.2);  // defaults apply
}

struct BadScene {
  const char* name;
  std::string yaml;
  SceneErrc code;
  std::string line_prefix;  // "file:line:" the message must start with
  std::vector<std::string> says;
};

// Short names in test listings (ctest shows the parameter).
void PrintTo(const BadScene& c, std::ostream* os) { *os << c.name; }

class BadSceneTest : public ::testing::TestWithParam<BadScene> {};

TEST_P(BadSceneTest, IsRejectedWithItsReason) {
  const BadScene& c = GetParam();
  auto scene = parse_scene(c.yaml, "bad.yaml");
  ASSERT_FALSE(scene.ok()) << c.name << " was accepted";
  const Error& e = scene.error();
  EXPECT_EQ(e.code, make_error_code(c.code)) << e.message;
  EXPECT_EQ(e.message.rfind(c.line_prefix, 0), 0u) << "message should start with '" << c.line_prefix << "': " << e.message;
  for (const auto& s : c.says) EXPECT_NE(e.message.find(s), std::string::npos) << "'" << s << "' missing in: " << e.message;
  EXPECT_EQ(e.message.find('\n'), std::string::npos) << "one line: " << e.message;
}

INSTANTIATE_TEST_SUITE_P(
    EveryRule, BadSceneTest,
    ::testing::Values(
        BadScene{"syntax", "scene: [unclosed\nrooms: {", SceneErrc::syntax, "bad.yaml:", {"not valid YAML"}},
        BadScene{"unknown_top_key", with("seed: 7\n", "seed: 7\ncolour: red\n"), SceneErrc::unknown_key, "bad.yaml:4:", {"colour", "unknown key"}},
        BadScene{"unknown_nested_key", with("    width: 0.82\n", "    widht: 0.82\n"), SceneErrc::unknown_key, "bad.yaml:20:", {"openings[0].widht", "did you mean 'width'"}},
        BadScene{"missing_field", with("    ceiling: 2.60\n    outline: [[0,0]", "    outline: [[0,0]"), SceneErrc::missing_key, "bad.yaml:6:", {"rooms[0].ceiling", "missing"}},
        BadScene{"polygon_not_simple", with("[[0,0], [5.0,0], [5.0,4.0], [0,4.0]]", "[[0,0], [5.0,4.0], [5.0,0], [0,4.0]]"), SceneErrc::bad_outline, "bad.yaml:9:", {"rooms[0].outline", "not simple"}},
        BadScene{"clockwise_outline", with("[[0,0], [5.0,0], [5.0,4.0], [0,4.0]]", "[[0,0], [0,4.0], [5.0,4.0], [5.0,0]]"), SceneErrc::bad_outline, "bad.yaml:9:", {"counter-clockwise"}},
        BadScene{"opening_wider_than_wall", with("    width: 0.82\n", "    width: 3.5\n"), SceneErrc::bad_opening, "bad.yaml:15:", {"openings[0] (D1)", "wider than its wall", "4 m long"}},
        BadScene{"openings_overlap", with("    room: living\n    edge: 0\n    offset: 1.50\n", "    room: living\n    edge: 1\n    offset: 1.50\n"), SceneErrc::bad_opening, "bad.yaml:25:", {"openings[1] (W1) overlaps openings[0] (D1)", "living/w1"}},
        BadScene{"opening_higher_than_room", with("    sill: 0.90\n", "    sill: 1.50\n"), SceneErrc::bad_opening, "bad.yaml:25:", {"higher than the room"}},
        BadScene{"window_without_sill", with("    sill: 0.90\n", ""), SceneErrc::missing_key, "bad.yaml:", {"openings[1].sill", "needs a sill"}},
        BadScene{"edge_out_of_range", with("    edge: 1\n", "    edge: 4\n"), SceneErrc::bad_value, "bad.yaml:15:", {"edge: 4 is out of range"}},
        BadScene{"furniture_through_wall", with("pose: [1.2, 3.0, 0]", "pose: [0.5, 3.0, 0]"), SceneErrc::intersection, "bad.yaml:38:", {"furniture[0] (T1)", "intersects a wall of room 'living'"}},
        BadScene{"furniture_through_furniture", with("  - {fm_id: WR1,", "  - {fm_id: T2, model: table-120x80, room: living, pose: [1.5, 2.8, 30], tag: E28011700000020A1B2C3D99}\n  - {fm_id: WR1,"), SceneErrc::intersection, "bad.yaml:39:", {"furniture[1] (T2) intersects furniture[0] (T1)"}},
        BadScene{"furniture_through_column", with("pose: [1.2, 3.0, 0]", "pose: [2.5, 2.3, 0]"), SceneErrc::intersection, "bad.yaml:38:", {"intersects columns[0] (K1)"}},
        BadScene{"duplicate_fm_id", with("{fm_id: WR1,", "{fm_id: T1,"), SceneErrc::duplicate, "bad.yaml:39:", {"fm_id", "'T1' is already used"}},
        BadScene{"duplicate_tag", with("E28011700000020A1B2C3D43", "e28011700000020a1b2c3d41"), SceneErrc::duplicate, "bad.yaml:39:", {"tag", "already on furniture[0] (T1)"}},
        BadScene{"duplicate_id", with("id: K1,", "id: D1,"), SceneErrc::duplicate, "bad.yaml:36:", {"'D1' is already used by openings[0]"}},
        BadScene{"station_outside", with("  - [6.5, 1.6]\n", "  - [5.07, 1.6]\n"), SceneErrc::bad_station, "bad.yaml:45:", {"stations[1]", "outside every room"}},
        BadScene{"station_in_furniture", with("  - [6.5, 1.6]\n", "  - [1.2, 3.0]\n"), SceneErrc::bad_station, "bad.yaml:45:", {"stations[1]", "furniture[0] (T1)"}},
        BadScene{"non_positive_size", with("radius: 0.15", "radius: 0"), SceneErrc::bad_value, "bad.yaml:36:", {"columns[0].radius", "must be positive"}},
        BadScene{"not_a_number", with("    height: 2.03\n", "    height: tall\n"), SceneErrc::bad_value, "bad.yaml:21:", {"openings[0].height", "expected a number"}},
        BadScene{"unknown_model", with("model: table-120x80", "model: table-999"), SceneErrc::bad_reference, "bad.yaml:38:", {"no model 'table-999'"}},
        BadScene{"unknown_room", with("    room: living\n    edge: 1\n", "    room: attic\n    edge: 1\n"), SceneErrc::bad_reference, "bad.yaml:15:", {"no room 'attic'"}},
        BadScene{"column_through_wall", with("center: [2.5, 2.0]", "center: [4.9, 2.0]"), SceneErrc::intersection, "bad.yaml:36:", {"columns[0] (K1)", "intersects a wall"}},
        BadScene{"clutter_through_wall", with("center: [4.0, 0.6, 0.40]", "center: [4.5, 0.6, 0.40]"), SceneErrc::intersection, "bad.yaml:41:", {"clutter[0] (box)", "intersects a wall"}},
        BadScene{"curtain_unknown_opening", with("opening: W1", "opening: W9"), SceneErrc::bad_reference, "bad.yaml:42:", {"no opening 'W9'"}},
        BadScene{"bad_scene_name", with("scene: two-rooms", "scene: Two Rooms"), SceneErrc::bad_value, "bad.yaml:1:", {"[a-z0-9-]+"}},
        // The base drives straight between stations (issue 15): through the wall below door D1,
        // through it but 10 cm from its jamb, and through the door once it is closed.
        BadScene{"leg_through_wall", with("  - [6.5, 1.6]\n", "  - [6.5, 0.8]\n"), SceneErrc::bad_station, "bad.yaml:45:", {"plan leg stations[0] (2.5, 1.6) -> stations[1] (6.5, 0.8) crosses wall living/w1 at (5, 1.1)", "not through an open door"}},
        BadScene{"leg_grazing_a_jamb", with("  - [2.5, 1.6]\n  - [6.5, 1.6]\n", "  - [2.5, 1.3]\n  - [6.5, 1.3]\n"), SceneErrc::bad_station, "bad.yaml:45:", {"plan leg stations[0]", "passes living/w1's doorway at (5, 1.3), 0.1 m from a jamb"}},
        // 0.25 m from the jamb clears the base's 0.15 m, but 4.5 m into the leg the odometry's
        // heading drift (1 deg/m, two sigmas) can carry it 0.35 m sideways.
        BadScene{"leg_drifting_into_a_jamb", with("  - [2.5, 1.6]\n  - [6.5, 1.6]\n", "  - [0.5, 1.45]\n  - [6.5, 1.45]\n"), SceneErrc::bad_station, "bad.yaml:45:", {"passes living/w1's doorway at (5, 1.45), 0.25 m from a jamb and 4.5 m into the leg", "carries the base up to 0.353 m sideways: it needs 0.503 m", "start the leg on the door's axis"}},
        BadScene{"leg_through_closed_door", with("    state: open\n    leaf_angle_deg: 75\n", "    state: closed\n"), SceneErrc::bad_station, "bad.yaml:44:", {"crosses wall living/w1", "not through an open door"}},
        BadScene{"leg_from_the_start", with("stations:\n", "robot: {start: [7.0, 3.0, 0]}\nstations:\n"), SceneErrc::bad_station, "bad.yaml:", {"plan leg robot.start (7, 3) -> stations[0] (2.5, 1.6) crosses wall"}},
        BadScene{"door_without_state", with("    state: open\n    leaf_angle_deg: 75\n", ""), SceneErrc::missing_key, "bad.yaml:", {"openings[0].state"}}),
    [](const ::testing::TestParamInfo<BadScene>& param_info) { return std::string(param_info.param.name); });

// The same leg with odometry that does not drift in heading passes: the margin is the drift's.
TEST(SceneValidation, ALegNearAJambPassesWhenTheOdometryHoldsItsHeading) {
  const std::string yaml = with("  - [2.5, 1.6]\n  - [6.5, 1.6]\n", "  - [0.5, 1.45]\n  - [6.5, 1.45]\n") + "robot: {start: [0.5, 1.45, 0], odometry_drift: {distance_pct: 2.0, yaw_deg_per_m: 0.0}}\n";
  auto scene = parse_scene(yaml, "steady.yaml");
  EXPECT_TRUE(scene.ok()) << scene.error().message;
}

// An opening declared on one room's face is cut through the neighbour's face too, so a
// second opening there, overlapping it, is rejected.
TEST(SceneValidation, OverlapThroughASharedWall) {
  const std::string yaml = with("columns:", "  - {id: D2, type: passage, room: kitchen, edge: 3, offset: 1.5, width: 1.0, height: 2.0}\ncolumns:");
  auto scene = parse_scene(yaml, "shared.yaml");
  ASSERT_FALSE(scene.ok());
  EXPECT_EQ(scene.error().code, make_error_code(SceneErrc::bad_opening));
  EXPECT_NE(scene.error().message.find("openings[2] (D2) overlaps openings[0] (D1) on wall"), std::string::npos)
      << scene.error().message;
}

TEST(SceneLoader, MissingFileAndUnknownName) {
  auto missing = load_scene("/nonexistent/scene.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, make_error_code(SceneErrc::not_found));
  EXPECT_NE(missing.error().message.find("/nonexistent/scene.yaml"), std::string::npos);
  auto unknown = find_scene("no-such-scene");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().message.find("no scene named 'no-such-scene'"), std::string::npos);
}

}  // namespace
}  // namespace tlsbim::sim

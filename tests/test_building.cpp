#include <gtest/gtest.h>

#include "tlsbim/scene/building.hpp"
#include "tlsbim/scene/scene_loader.hpp"

namespace tlsbim::sim {
namespace {

const char* kTwoRooms = R"(scene: two-rooms
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - {id: a, floor: 0, ceiling: 2.5, outline: [[0,0], [5,0], [5,4], [0,4]]}
  - {id: b, floor: 0, ceiling: 2.5, outline: [[5.15,0], [8,0], [8,4], [5.15,4]]}
  - {id: l, floor: 0, ceiling: 2.5, outline: [[0,10], [4,10], [4,12], [2,12], [2,14], [0,14]]}
openings:
  - {id: D1, type: door, room: a, edge: 1, offset: 1.0, width: 0.9, height: 2.0, state: closed}
stations: [[2, 2]]
)";

const WallFace& find(const std::vector<WallFace>& walls, const std::string& id) {
  for (const auto& w : walls) {
    if (w.id == id) return w;
  }
  throw std::runtime_error("no wall " + id);
}

TEST(Building, SharedWallHasItsThicknessAndNeighbour) {
  auto scene = parse_scene(kTwoRooms, "two-rooms");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  const auto walls = derive_walls(scene.value());
  EXPECT_EQ(walls.size(), 4u + 4u + 6u);
  const WallFace& a1 = find(walls, "a/w1");
  const WallFace& b3 = find(walls, "b/w3");
  EXPECT_FALSE(a1.exterior);
  EXPECT_NEAR(a1.thickness, 0.15, 1e-12);
  ASSERT_EQ(a1.neighbours.size(), 1u);
  EXPECT_EQ(walls[static_cast<std::size_t>(a1.neighbours[0])].id, "b/w3");
  EXPECT_NEAR(b3.thickness, 0.15, 1e-12);
  const WallFace& a0 = find(walls, "a/w0");
  EXPECT_TRUE(a0.exterior);
  EXPECT_NEAR(a0.thickness, 0.30, 1e-12);
  EXPECT_NEAR(a0.inward_normal.y(), 1.0, 1e-12);  // into the room
}

TEST(Building, OpeningIsCutThroughTheNeighbourFace) {
  auto scene = parse_scene(kTwoRooms, "two-rooms");
  ASSERT_TRUE(scene.ok());
  const auto walls = derive_walls(scene.value());
  const WallFace& a1 = find(walls, "a/w1");
  const WallFace& b3 = find(walls, "b/w3");
  ASSERT_EQ(a1.holes.size(), 1u);
  ASSERT_EQ(b3.holes.size(), 1u);
  // a/w1 runs (5,0)->(5,4): the door spans y 1.0..1.9. b/w3 runs (5.15,4)->(5.15,0): u = 4 - y.
  EXPECT_NEAR(a1.holes[0].u0, 1.0, 1e-12);
  EXPECT_NEAR(b3.holes[0].u0, 2.1, 1e-12);
  EXPECT_NEAR(b3.holes[0].u1, 3.0, 1e-12);
  EXPECT_NEAR(b3.holes[0].v1, 2.0, 1e-12);
}

TEST(Building, ReflexCornersAreFlagged) {
  auto scene = parse_scene(kTwoRooms, "two-rooms");
  ASSERT_TRUE(scene.ok());
  const auto walls = derive_walls(scene.value());
  // The L-shaped room turns right at (4,12)->(2,12)->(2,14): vertex (2,12) is reflex.
  EXPECT_FALSE(find(walls, "l/w2").convex_end);
  EXPECT_FALSE(find(walls, "l/w3").convex_start);
  EXPECT_TRUE(find(walls, "l/w0").convex_start);
  EXPECT_TRUE(find(walls, "l/w0").convex_end);
}

}  // namespace
}  // namespace tlsbim::sim

// The B-Rep from plane equations: closed, consistently oriented, and Euler-Poincare holds
// with one through-hole per column; a damaged B-Rep fails the check.
#include <gtest/gtest.h>

#include "tlsbim/processing/brep.hpp"

namespace tlsbim::proc {
namespace {

// An L-shaped room, walls as planes with normals into the room, counter-clockwise.
struct LRoom {
  Room room;
  std::vector<Wall> walls;
  LRoom() {
    const std::vector<Eigen::Vector2d> corners{{0, 0}, {6, 0}, {6, 3}, {3, 3}, {3, 5}, {0, 5}};
    room.id = "room-1";
    room.floor_plane = {0, 0, 1, -0.0};
    room.ceiling_plane = {0, 0, -1, 2.6};
    for (std::size_t i = 0; i < corners.size(); ++i) {
      const Eigen::Vector2d a = corners[i], b = corners[(i + 1) % corners.size()];
      const Eigen::Vector2d d = (b - a).normalized(), n(-d.y(), d.x());
      Wall w;
      w.id = room.id + "/w" + std::to_string(i);
      w.plane << n.x(), n.y(), 0.0, -n.dot(a);
      w.start = a;
      w.end = b;
      room.walls.push_back(static_cast<int>(walls.size()));
      walls.push_back(w);
    }
  }
};

TEST(BRep, RoomWithoutColumnsIsAClosedSphere) {
  LRoom l;
  auto b = build_room_brep(l.room, l.walls, {});
  ASSERT_TRUE(b.ok()) << b.error().message;
  const TopologyReport t = check_topology(b.value(), 0);
  EXPECT_TRUE(t.ok()) << (t.problems.empty() ? "" : t.problems.front());
  EXPECT_EQ(t.vertices, 12);
  EXPECT_EQ(t.edges, 18);
  EXPECT_EQ(t.faces, 8);
  EXPECT_EQ(t.vertices - t.edges + t.faces, 2);  // Euler characteristic of a closed shell
  // Every edge knows two different faces; vertex (6, 3) at the floor is a wall-wall-floor corner.
  for (const auto& e : b->edges) EXPECT_NE(e.face_a, e.face_b);
  bool found = false;
  for (const auto& v : b->vertices) found = found || (v - Eigen::Vector3d(6, 3, 0)).norm() < 1e-9;
  EXPECT_TRUE(found);
}

TEST(BRep, ColumnsAreThroughHoles) {
  LRoom l;
  Column box, round;
  box.id = "room-1/k1";
  box.shape = Column::Shape::box;
  box.center = {1.5, 1.5};
  box.size = {0.3, 0.4};
  box.yaw = 0.2;
  round.id = "room-1/k2";
  round.shape = Column::Shape::circle;
  round.center = {1.5, 4.0};
  round.radius = 0.15;
  auto b = build_room_brep(l.room, l.walls, {box, round});
  ASSERT_TRUE(b.ok());
  const TopologyReport t = check_topology(b.value(), 2);
  EXPECT_TRUE(t.ok()) << (t.problems.empty() ? "" : t.problems.front());
  EXPECT_EQ(t.euler_poincare, 0);
  EXPECT_EQ(t.loops, t.faces + 4);  // floor and ceiling each gain one inner loop per column
  // The same solid claimed to have no hole breaks Euler-Poincare.
  EXPECT_FALSE(check_topology(b.value(), 0).ok());
}

TEST(BRep, DamagedTopologyIsCaught) {
  LRoom l;
  auto b = build_room_brep(l.room, l.walls, {});
  ASSERT_TRUE(b.ok());
  BRep broken = b.value();
  broken.faces.pop_back();  // a wall missing: its edges now bound one face only
  EXPECT_FALSE(check_topology(broken, 0).closed);
  BRep flipped = b.value();
  auto& loop = flipped.faces[2].loops[0];
  for (auto& u : loop) u.forward = !u.forward;  // one face turned inside out
  EXPECT_FALSE(check_topology(flipped, 0).ok());
}

TEST(BRep, TooFewWallsIsAnError) {
  LRoom l;
  l.room.walls.resize(2);
  EXPECT_FALSE(build_room_brep(l.room, l.walls, {}).ok());
}

}  // namespace
}  // namespace tlsbim::proc

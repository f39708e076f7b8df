// The two built-in scenes hold what issue 2 asks of them, counted from the loaded model.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "tlsbim/scene/building.hpp"
#include "tlsbim/scene/ground_truth.hpp"
#include "tlsbim/scene/scene_loader.hpp"

namespace tlsbim::sim {
namespace {

Scene load_builtin(const std::string& name) {
  auto path = find_scene(std::string(TLSBIM_SCENE_DIR) + "/" + name + ".yaml");
  EXPECT_TRUE(path.ok()) << path.error().message;
  auto scene = load_scene(path.value());
  EXPECT_TRUE(scene.ok()) << scene.error().message;
  return scene.ok() ? scene.value() : Scene{};
}

struct Counts {
  std::size_t doors_open = 0, doors_closed = 0, windows = 0, tables = 0, chairs_discrete = 0, chairs_continuous = 0,
              wardrobes = 0, baskets = 0, curtains = 0, pictures = 0, boxes = 0, skirting = 0;
};

Counts count(const Scene& s) {
  Counts c;
  for (const auto& o : s.openings) {
    if (o.type == OpeningType::door) (o.state == DoorState::open ? c.doors_open : c.doors_closed)++;
    if (o.type == OpeningType::window) c.windows++;
  }
  for (const auto& f : s.furniture) {
    const FurnitureModel& m = s.catalog.at(f.model);
    switch (m.cls) {
      case FurnitureClass::table: c.tables++; break;
      case FurnitureClass::chair: (m.continuous ? c.chairs_continuous : c.chairs_discrete)++; break;
      case FurnitureClass::wardrobe: c.wardrobes++; break;
      case FurnitureClass::basket: c.baskets++; break;
    }
  }
  for (const auto& k : s.clutter) {
    c.curtains += std::holds_alternative<Curtain>(k);
    c.pictures += std::holds_alternative<Picture>(k);
    c.boxes += std::holds_alternative<ClutterBox>(k);
    c.skirting += std::holds_alternative<Skirting>(k);
  }
  return c;
}

TEST(BuiltinScenes, ListedOnTheSearchPath) {
  std::set<std::string> names;
  for (const auto& p : list_scenes()) names.insert(p.stem().string());
  EXPECT_TRUE(names.count("living-room"));
  EXPECT_TRUE(names.count("school-floor"));
}

TEST(BuiltinScenes, LivingRoomAfterThePaper) {
  const Scene s = load_builtin("living-room");
  ASSERT_EQ(s.rooms.size(), 1u);
  const Room& room = s.rooms[0];
  EXPECT_NEAR(room.ceiling - room.floor, 2.6, 1e-9);
  EXPECT_GE(room.outline.size(), 12u);
  // Not rectangular, and at least one wall off the 90-degree grid.
  std::size_t oblique = 0;
  for (std::size_t i = 0; i < room.outline.size(); ++i) {
    const Eigen::Vector2d d = room.outline[(i + 1) % room.outline.size()] - room.outline[i];
    const double a = std::fmod(std::abs(std::atan2(d.y(), d.x())), M_PI_2);
    oblique += (a > 1e-3 && a < M_PI_2 - 1e-3) ? 1 : 0;
  }
  EXPECT_GE(oblique, 1u);
  const Counts c = count(s);
  EXPECT_EQ(c.doors_open, 1u);
  EXPECT_EQ(c.doors_closed, 1u);
  EXPECT_EQ(c.windows, 1u);
  for (const auto& o : s.openings) EXPECT_TRUE(o.molding.has_value()) << o.id << " has no molding";
  EXPECT_GE(c.curtains, 1u);
  EXPECT_GE(c.pictures, 1u);
  EXPECT_GE(c.boxes, 1u);  // the sofa
  EXPECT_GE(c.skirting, 1u);
  EXPECT_EQ(s.columns.size(), 1u);
  EXPECT_EQ(c.tables, 3u);
  EXPECT_EQ(c.chairs_discrete + c.chairs_continuous, 5u);
  EXPECT_GE(c.chairs_discrete, 1u);
  EXPECT_GE(c.chairs_continuous, 1u);
  EXPECT_EQ(c.wardrobes, 2u);
  EXPECT_EQ(c.baskets, 2u);
  for (const auto& f : s.furniture) EXPECT_FALSE(f.tag.empty());
  EXPECT_EQ(s.stations.size(), 5u);
}

TEST(BuiltinScenes, SchoolFloor) {
  const Scene s = load_builtin("school-floor");
  EXPECT_EQ(s.rooms.size(), 6u);
  const Counts c = count(s);
  EXPECT_EQ(c.doors_open + c.doors_closed, 5u);
  EXPECT_EQ(c.windows, 15u);
  EXPECT_EQ(s.columns.size(), 2u);
  EXPECT_EQ(c.chairs_discrete + c.chairs_continuous, 33u);
  EXPECT_EQ(c.tables, 15u);
  EXPECT_EQ(c.baskets, 4u);
  EXPECT_EQ(s.stations.size(), 30u);
  // Every classroom opens onto the corridor through its door.
  const GroundTruth gt = derive_ground_truth(s);
  EXPECT_EQ(gt.room_links.size(), 5u);
  const Room* corridor = s.find_room("corridor");
  ASSERT_NE(corridor, nullptr);
  const int corridor_index = static_cast<int>(corridor - s.rooms.data());
  for (const auto& [a, b] : gt.room_links) EXPECT_TRUE(a == corridor_index || b == corridor_index);
  // Walls between rooms are shared, 0.15 m thick.
  std::size_t shared = 0;
  for (const auto& w : gt.walls) {
    if (w.exterior) continue;
    ++shared;
    EXPECT_NEAR(w.thickness, 0.15, 1e-9) << w.id;
  }
  EXPECT_GE(shared, 5u + 4u * 2u);
}

}  // namespace
}  // namespace tlsbim::sim

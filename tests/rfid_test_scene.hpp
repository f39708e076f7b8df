// A small two-room scene for the RFID tests: a table and a chair next to the robot's test
// pose in the living room, a basket far across it, a basket just behind the shared wall, a
// wardrobe, and a grid of 24 baskets in the kitchen for MORE paging.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "tlsbim/scene/scene_loader.hpp"

namespace tlsbim::rfid_test {

inline std::string grid_tag(int i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "E2801170000002FF000000%02X", i);
  return buf;
}

inline constexpr const char* kTable = "E28011700000020A1B2C3D41";
inline constexpr const char* kChair = "E28011700000020A1B2C3D42";
inline constexpr const char* kWardrobe = "E28011700000020A1B2C3D43";
inline constexpr const char* kBehindWall = "E28011700000020A1B2C3D44";
inline constexpr const char* kFarBasket = "E28011700000020A1B2C3D50";
inline constexpr int kGridTags = 24;

inline std::string scene_yaml() {
  std::string y = R"(scene: rfid-two-rooms
description: Two rooms, a door, tagged furniture
seed: 11
rfid: {read_range: 2.5, wall_attenuation_db: 12}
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
  - {id: D1, type: door, room: living, edge: 1, offset: 1.20, width: 0.82, height: 2.03, state: open, leaf_angle_deg: 75}
furniture:
  - {fm_id: T1, model: table-120x80, room: living, pose: [1.2, 3.0, 0], tag: E28011700000020A1B2C3D41}
  - {fm_id: C1, model: chair-4leg, room: living, pose: [0.6, 1.3, 0], tag: E28011700000020A1B2C3D42}
  - {fm_id: B1, model: basket-round, room: living, pose: [4.6, 3.6, 0], tag: E28011700000020A1B2C3D50}
  - {fm_id: WR1, model: wardrobe-100, room: kitchen, pose: [7.4, 3.6, 0], tag: E28011700000020A1B2C3D43}
  - {fm_id: BW, model: basket-round, room: kitchen, pose: [5.45, 3.6, 0], tag: E28011700000020A1B2C3D44}
)";
  for (int i = 0; i < kGridTags; ++i) {
    const double x = 5.9 + 0.35 * (i % 6), yy = 0.4 + 0.35 * (i / 6);
    char line[200];
    std::snprintf(line, sizeof line, "  - {fm_id: K%02d, model: basket-round, room: kitchen, pose: [%.2f, %.2f, 0], tag: %s}\n", i, x, yy,
                  grid_tag(i).c_str());
    y += line;
  }
  y += "stations:\n  - [2.5, 1.2]\n";
  return y;
}

inline const sim::Scene& scene() {
  static const sim::Scene s = [] {
    auto r = sim::parse_scene(scene_yaml(), "rfid-two-rooms.yaml");
    if (!r.ok()) ADD_FAILURE() << r.error().message;
    return r.ok() ? *r : sim::Scene{};
  }();
  return s;
}

}  // namespace tlsbim::rfid_test

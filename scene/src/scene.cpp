#include "tlsbim/scene/scene.hpp"

#include "tlsbim/scene/geometry2d.hpp"

namespace tlsbim::sim {

const Room* Scene::find_room(const std::string& id) const {
  for (const auto& r : rooms) {
    if (r.id == id) return &r;
  }
  return nullptr;
}

const Opening* Scene::find_opening(const std::string& id) const {
  for (const auto& o : openings) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

int Scene::room_at(double x, double y) const {
  for (std::size_t i = 0; i < rooms.size(); ++i) {
    if (point_in_polygon(rooms[i].outline, {x, y})) return static_cast<int>(i);
  }
  return -1;
}

std::map<std::string, FurnitureModel> builtin_catalog() {
  std::map<std::string, FurnitureModel> c;
  FurnitureModel table;
  table.name = "table-120x80";
  table.cls = FurnitureClass::table;
  table.top = {1.20, 0.80, 0.03};
  table.height = 0.74;
  table.legs = 4;
  table.leg = 0.05;
  c[table.name] = table;

  FurnitureModel chair4;
  chair4.name = "chair-4leg";
  chair4.cls = FurnitureClass::chair;
  chair4.continuous = false;
  chair4.legs = 4;
  chair4.seat = {0.45, 0.45};
  chair4.seat_height = 0.46;
  chair4.back_height = 0.90;
  chair4.leg = 0.03;
  c[chair4.name] = chair4;

  FurnitureModel chair5;
  chair5.name = "chair-5star";
  chair5.cls = FurnitureClass::chair;
  chair5.continuous = true;
  chair5.arms = 5;
  chair5.arm_length = 0.33;
  chair5.seat = {0.48, 0.48};
  chair5.seat_height = 0.48;
  chair5.back_height = 1.00;
  c[chair5.name] = chair5;

  FurnitureModel wardrobe;
  wardrobe.name = "wardrobe-100";
  wardrobe.cls = FurnitureClass::wardrobe;
  wardrobe.size = {1.00, 0.60, 2.00};
  c[wardrobe.name] = wardrobe;

  FurnitureModel round_basket;
  round_basket.name = "basket-round";
  round_basket.cls = FurnitureClass::basket;
  round_basket.round_section = true;
  round_basket.radius = 0.14;
  round_basket.height = 0.30;
  c[round_basket.name] = round_basket;

  FurnitureModel square_basket;
  square_basket.name = "basket-square";
  square_basket.cls = FurnitureClass::basket;
  square_basket.round_section = false;
  square_basket.section = {0.26, 0.26};
  square_basket.height = 0.32;
  c[square_basket.name] = square_basket;
  return c;
}

const char* to_string(FurnitureClass c) {
  switch (c) {
    case FurnitureClass::table: return "table";
    case FurnitureClass::chair: return "chair";
    case FurnitureClass::wardrobe: return "wardrobe";
    case FurnitureClass::basket: return "basket";
  }
  return "unknown";
}

const char* to_string(OpeningType t) {
  switch (t) {
    case OpeningType::door: return "door";
    case OpeningType::window: return "window";
    case OpeningType::passage: return "passage";
  }
  return "unknown";
}

}  // namespace tlsbim::sim

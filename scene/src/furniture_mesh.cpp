// Parametric furniture catalog meshes (table, 4-leg chair, 5-star chair, wardrobe, baskets).
#include <cmath>

#include "tlsbim/scene/scene_mesh.hpp"

namespace tlsbim::sim {
namespace {

using V3 = Eigen::Vector3f;

TriangleMesh box(float x0, float y0, float z0, float x1, float y1, float z1, Material m) {
  return make_box(V3(x0, y0, z0), V3(x1, y1, z1), id(m));
}

TriangleMesh table_mesh(const FurnitureModel& t) {
  TriangleMesh mesh;
  const auto l = static_cast<float>(t.top.x()), w = static_cast<float>(t.top.y()), th = static_cast<float>(t.top.z());
  const auto h = static_cast<float>(t.height), leg = static_cast<float>(t.leg);
  mesh.append(box(-l / 2, -w / 2, h - th, l / 2, w / 2, h, Material::wood));
  if (t.legs == 4) {
    const float inset = leg / 2 + 0.03f;
    for (const float sx : {-1.0f, 1.0f}) {
      for (const float sy : {-1.0f, 1.0f}) {
        const float cx = sx * (l / 2 - inset), cy = sy * (w / 2 - inset);
        mesh.append(box(cx - leg / 2, cy - leg / 2, 0, cx + leg / 2, cy + leg / 2, h - th, Material::metal));
      }
    }
  } else {  // pedestal
    mesh.append(make_cylinder(0, 0, 0.04f, 0.02f, h - th, 24, id(Material::metal)));
    mesh.append(make_cylinder(0, 0, std::min(l, w) * 0.35f, 0, 0.02f, 32, id(Material::metal)));
  }
  return mesh;
}

TriangleMesh discrete_chair_mesh(const FurnitureModel& c) {
  TriangleMesh mesh;
  const auto sx = static_cast<float>(c.seat.x()), sy = static_cast<float>(c.seat.y());
  const auto sh = static_cast<float>(c.seat_height), bh = static_cast<float>(c.back_height), leg = static_cast<float>(c.leg);
  constexpr float kSeat = 0.04f, kBack = 0.03f;
  mesh.append(box(-sx / 2, -sy / 2, sh - kSeat, sx / 2, sy / 2, sh, Material::wood));
  for (const float ix : {-1.0f, 1.0f}) {
    for (const float iy : {-1.0f, 1.0f}) {
      const float cx = ix * (sx / 2 - leg / 2 - 0.01f), cy = iy * (sy / 2 - leg / 2 - 0.01f);
      mesh.append(box(cx - leg / 2, cy - leg / 2, 0, cx + leg / 2, cy + leg / 2, sh - kSeat, Material::wood));
    }
  }
  // Backrest on the -x side: two posts and a panel.
  const float back_bottom = sh + 0.12f;
  for (const float iy : {-1.0f, 1.0f}) {
    const float cy = iy * (sy / 2 - kBack / 2);
    mesh.append(box(-sx / 2, cy - kBack / 2, sh, -sx / 2 + kBack, cy + kBack / 2, back_bottom, Material::wood));
  }
  mesh.append(box(-sx / 2, -sy / 2, back_bottom, -sx / 2 + kBack, sy / 2, bh, Material::wood));
  return mesh;
}

TriangleMesh star_chair_mesh(const FurnitureModel& c) {
  TriangleMesh mesh;
  const auto sx = static_cast<float>(c.seat.x()), sy = static_cast<float>(c.seat.y());
  const auto sh = static_cast<float>(c.seat_height), bh = static_cast<float>(c.back_height);
  const auto arm = static_cast<float>(c.arm_length);
  constexpr float kSeat = 0.06f, kArmWidth = 0.04f, kArmLow = 0.05f, kArmHigh = 0.09f, kCaster = 0.025f;
  for (int i = 0; i < c.arms; ++i) {
    const float a = static_cast<float>(2.0 * M_PI * i / c.arms);
    TriangleMesh arm_mesh = box(0, -kArmWidth / 2, kArmLow, arm, kArmWidth / 2, kArmHigh, Material::plastic);
    mesh.append(arm_mesh, Eigen::Isometry3f(Eigen::AngleAxisf(a, V3::UnitZ())));
    mesh.append(make_cylinder((arm - kCaster) * std::cos(a), (arm - kCaster) * std::sin(a), kCaster, 0, kArmLow, 12,
                              id(Material::plastic)));
  }
  mesh.append(make_cylinder(0, 0, 0.03f, kArmHigh, sh - kSeat, 16, id(Material::metal)));
  mesh.append(box(-sx / 2, -sy / 2, sh - kSeat, sx / 2, sy / 2, sh, Material::fabric));
  const float back_bottom = sh + 0.10f;
  mesh.append(box(-sx / 2 - 0.02f, -0.025f, sh - kSeat, -sx / 2 + 0.01f, 0.025f, back_bottom, Material::metal));
  mesh.append(box(-sx / 2 - 0.02f, -sy / 2 + 0.02f, back_bottom, -sx / 2 + 0.01f, sy / 2 - 0.02f, bh, Material::fabric));
  return mesh;
}

TriangleMesh basket_mesh(const FurnitureModel& b) {
  const auto h = static_cast<float>(b.height);
  if (b.round_section) return make_cylinder(0, 0, static_cast<float>(b.radius), 0, h, 48, id(Material::plastic), true, false);
  TriangleMesh mesh;
  const auto x = static_cast<float>(b.section.x()) / 2, y = static_cast<float>(b.section.y()) / 2;
  const auto m = id(Material::plastic);
  mesh.add_quad(V3(-x, -y, 0), V3(-x, y, 0), V3(x, y, 0), V3(x, -y, 0), m);
  mesh.add_quad(V3(-x, -y, 0), V3(x, -y, 0), V3(x, -y, h), V3(-x, -y, h), m);
  mesh.add_quad(V3(x, -y, 0), V3(x, y, 0), V3(x, y, h), V3(x, -y, h), m);
  mesh.add_quad(V3(x, y, 0), V3(-x, y, 0), V3(-x, y, h), V3(x, y, h), m);
  mesh.add_quad(V3(-x, y, 0), V3(-x, -y, 0), V3(-x, -y, h), V3(-x, y, h), m);
  return mesh;
}

}  // namespace

TriangleMesh make_furniture_mesh(const FurnitureModel& model) {
  switch (model.cls) {
    case FurnitureClass::table: return table_mesh(model);
    case FurnitureClass::chair: return model.continuous ? star_chair_mesh(model) : discrete_chair_mesh(model);
    case FurnitureClass::wardrobe: {
      const Eigen::Vector3f s = model.size.cast<float>();
      return make_box(V3(-s.x() / 2, -s.y() / 2, 0), V3(s.x() / 2, s.y() / 2, s.z()), id(Material::wood));
    }
    case FurnitureClass::basket: return basket_mesh(model);
  }
  return {};
}

Footprint furniture_footprint(const FurnitureModel& model, double x, double y, double yaw_rad) {
  const Eigen::Vector2d c(x, y);
  switch (model.cls) {
    case FurnitureClass::table: return Footprint::rectangle(c, model.top.head<2>(), yaw_rad);
    case FurnitureClass::chair:
      if (model.continuous) return Footprint::circle(c, std::max(model.arm_length, 0.5 * model.seat.norm()));
      return Footprint::rectangle(c, model.seat, yaw_rad);
    case FurnitureClass::wardrobe: return Footprint::rectangle(c, model.size.head<2>(), yaw_rad);
    case FurnitureClass::basket:
      if (model.round_section) return Footprint::circle(c, model.radius);
      return Footprint::rectangle(c, model.section, yaw_rad);
  }
  return Footprint::circle(c, 0.0);
}

double furniture_height(const FurnitureModel& model) {
  switch (model.cls) {
    case FurnitureClass::table: return model.height;
    case FurnitureClass::chair: return model.back_height;
    case FurnitureClass::wardrobe: return model.size.z();
    case FurnitureClass::basket: return model.height;
  }
  return 0.0;
}

}  // namespace tlsbim::sim

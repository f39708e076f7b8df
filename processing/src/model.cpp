#include "tlsbim/processing/model.hpp"

namespace tlsbim::proc {
namespace {

// A plane n.x + d = 0 mapped by T: n' = R n, d' = d - n'.t.
Eigen::Vector4d map_plane(const Eigen::Vector4d& plane, const Eigen::Isometry3d& T) {
  const Eigen::Vector3d n = T.linear() * plane.head<3>();
  return {n.x(), n.y(), n.z(), plane.w() - n.dot(T.translation())};
}

Eigen::Vector2d map_xy(const Eigen::Vector2d& p, double z, const Eigen::Isometry3d& T) {
  return (T * Eigen::Vector3d(p.x(), p.y(), z)).head<2>();
}

}  // namespace

BuildingModel transformed(const BuildingModel& model, const Eigen::Isometry3d& T) {
  BuildingModel out = model;
  const double yaw = std::atan2(T.linear()(1, 0), T.linear()(0, 0));
  for (auto& w : out.walls) {
    w.plane = map_plane(w.plane, T);
    w.start = map_xy(w.start, 0.0, T);
    w.end = map_xy(w.end, 0.0, T);
  }
  for (auto& c : out.columns) {
    c.center = map_xy(c.center, 0.5 * (c.z0 + c.z1), T);
    c.yaw += yaw;
    c.z0 += T.translation().z();
    c.z1 += T.translation().z();
  }
  for (auto& r : out.rooms) {
    r.floor_plane = map_plane(r.floor_plane, T);
    r.ceiling_plane = map_plane(r.ceiling_plane, T);
    r.floor_z += T.translation().z();
    r.ceiling_z += T.translation().z();
    for (auto& p : r.outline) p = map_xy(p, r.floor_z, T);
    for (auto& v : r.brep.vertices) v = T * v;
    for (auto& f : r.brep.faces) f.plane = map_plane(f.plane, T);
  }
  return out;
}

}  // namespace tlsbim::proc

namespace tlsbim::proc {

double z_on(const Eigen::Vector4d& plane, const Eigen::Vector2d& xy) {
  return -(plane.x() * xy.x() + plane.y() * xy.y() + plane.w()) / plane.z();
}

bool inside_outline(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[i];
    const auto& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) in = !in;
  }
  return in;
}

const char* to_string(Opening::Type type) {
  switch (type) {
    case Opening::Type::door: return "door";
    case Opening::Type::window: return "window";
    case Opening::Type::passage: return "passage";
  }
  return "unknown";
}

const char* to_string(Opening::State state) {
  switch (state) {
    case Opening::State::none: return "none";
    case Opening::State::open: return "open";
    case Opening::State::closed: return "closed";
  }
  return "unknown";
}

const char* to_string(Opening::Side side) {
  switch (side) {
    case Opening::Side::none: return "none";
    case Opening::Side::molding: return "molding";
    case Opening::Side::recess: return "recess";
  }
  return "unknown";
}

}  // namespace tlsbim::proc

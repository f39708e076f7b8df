#include "tlsbim/evaluation/furniture_metrics.hpp"

#include <cmath>
#include <map>

#include "tlsbim/scene/scene_mesh.hpp"

namespace tlsbim::eval {
namespace {

// Surface points of the model, about one per 5 cm^2 (the paper's vertices, coarser).
std::vector<Eigen::Vector3d> surface_points(const TriangleMesh& mesh) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[static_cast<std::size_t>(t[0])].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[static_cast<std::size_t>(t[1])].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[static_cast<std::size_t>(t[2])].cast<double>();
    const double area = 0.5 * (b - a).cross(c - a).norm();
    const int k = std::max(1, static_cast<int>(std::round(std::sqrt(area * 2000.0 * 2.0))));
    for (int i = 0; i < k; ++i) {
      for (int j = 0; i + j < k; ++j) out.push_back(a + (i + 1.0 / 3.0) / k * (b - a) + (j + 1.0 / 3.0) / k * (c - a));
    }
  }
  return out;
}

// Turns about the item's z axis that leave its shape as it was.
std::vector<double> symmetries(const sim::FurnitureModel& m) {
  switch (m.cls) {
    case sim::FurnitureClass::table: return std::abs(m.top.x() - m.top.y()) < 1e-6 ? std::vector<double>{0, M_PI_2, M_PI, -M_PI_2} : std::vector<double>{0, M_PI};
    case sim::FurnitureClass::basket:
      if (m.round_section) {
        std::vector<double> any;
        for (int k = 0; k < 360; ++k) any.push_back(k * M_PI / 180.0);
        return any;
      }
      return std::abs(m.section.x() - m.section.y()) < 1e-6 ? std::vector<double>{0, M_PI_2, M_PI, -M_PI_2} : std::vector<double>{0, M_PI};
    default: return {0.0};
  }
}

}  // namespace

FurnitureMetrics evaluate_furniture(const std::vector<PlacedItem>& placed, const sim::Scene& scene) {
  FurnitureMetrics m;
  m.gt = scene.furniture.size();
  m.found = placed.size();
  std::map<std::string, std::string> model_of;  // FM id -> model
  for (const auto& f : scene.furniture) model_of[f.fm_id] = f.model;
  // The error of placing `item` at `T`, at its nearest symmetric pose.
  const auto error = [&](const sim::FurnitureItem& item, const Eigen::Isometry3d& T) {
    const sim::FurnitureModel& model = scene.catalog.at(item.model);
    const int r = scene.room_at(item.x, item.y);
    const double floor = r >= 0 ? scene.rooms[static_cast<std::size_t>(r)].floor : 0.0;
    Eigen::Isometry3d T_true = Eigen::Isometry3d::Identity();
    T_true.linear() = Eigen::AngleAxisd(item.yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T_true.translation() = Eigen::Vector3d(item.x, item.y, floor);
    const std::vector<Eigen::Vector3d> pts = surface_points(sim::make_furniture_mesh(model));
    FurnitureRow best;
    best.d_cm = 1e9;
    for (const double turn : symmetries(model)) {
      const Eigen::Isometry3d T_sym = T_true * Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ());
      double sum = 0.0;
      std::size_t within = 0;
      for (const auto& p : pts) {
        const double d = (T * p - T_sym * p).norm();
        sum += d;
        within += d < 0.025;
      }
      const double d_cm = 100.0 * sum / static_cast<double>(pts.size());
      if (d_cm < best.d_cm) {
        best.d_cm = d_cm;
        best.p_pct = 100.0 * static_cast<double>(within) / static_cast<double>(pts.size());
        best.mu_deg = Eigen::AngleAxisd(T_sym.linear().transpose() * T.linear()).angle() * 180.0 / M_PI;
        best.t_cm = 100.0 * (T.translation() - T_sym.translation()).norm();
      }
    }
    best.fm_id = item.fm_id;
    best.cls = sim::to_string(model.cls);
    return best;
  };
  // Items of one model look alike: a placed one is matched to the true instance of its model
  // it lies nearest (one to one, nearest pairs first, within the instance's footprint); which
  // tag is which comes from the RFID reads, not from the shape.
  std::vector<bool> used(placed.size(), false);
  std::vector<bool> done(scene.furniture.size(), false);
  struct Pair {
    double d;
    std::size_t truth, place;
    FurnitureRow row;
  };
  std::vector<Pair> pairs;
  for (std::size_t t = 0; t < scene.furniture.size(); ++t) {
    const auto& item = scene.furniture[t];
    if (!scene.catalog.count(item.model)) continue;
    for (std::size_t k = 0; k < placed.size(); ++k) {
      const auto at = model_of.find(placed[k].fm_id);
      if (at == model_of.end() || at->second != item.model) continue;
      // A placement describes an item only where it stands on it: its origin within the true
      // footprint's reach (half its larger side, or its radius); farther it is a false one.
      const sim::Footprint fp = sim::furniture_footprint(scene.catalog.at(item.model), item.x, item.y, item.yaw_deg * M_PI / 180.0);
      const double reach = std::max(fp.radius, fp.half_size.maxCoeff());
      if ((placed[k].T_world_item.translation().head<2>() - Eigen::Vector2d(item.x, item.y)).norm() > reach) continue;
      FurnitureRow row = error(item, placed[k].T_world_item);
      pairs.push_back({row.d_cm, t, k, row});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  for (const Pair& p : pairs) {
    if (done[p.truth] || used[p.place]) continue;
    done[p.truth] = used[p.place] = true;
    m.rows.push_back(p.row);
  }
  for (std::size_t t = 0; t < scene.furniture.size(); ++t) {
    if (!done[t]) m.missed_ids.push_back(scene.furniture[t].fm_id);
  }
  m.matched = m.rows.size();
  m.missed = m.missed_ids.size();
  for (std::size_t k = 0; k < placed.size(); ++k) {
    if (!used[k]) m.false_ids.push_back(placed[k].fm_id);
  }
  m.false_positive = m.false_ids.size();
  for (const auto& r : m.rows) {
    const double n = static_cast<double>(m.rows.size());
    m.d_cm_mean += r.d_cm / n;
    m.p_pct_mean += r.p_pct / n;
    m.mu_deg_mean += r.mu_deg / n;
    m.t_cm_mean += r.t_cm / n;
  }
  return m;
}

nlohmann::json furniture_block(const FurnitureMetrics& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : m.rows) {
    rows.push_back({{"fm_id", r.fm_id}, {"class", r.cls}, {"d_cm", r.d_cm}, {"P_pct", r.p_pct}, {"mu_deg", r.mu_deg}, {"t_cm", r.t_cm}});
  }
  return {{"gt", m.gt},           {"found", m.found},       {"matched", m.matched},         {"missed", m.missed},
          {"false", m.false_positive}, {"d_cm_mean", m.d_cm_mean}, {"P_pct_mean", m.p_pct_mean}, {"mu_deg_mean", m.mu_deg_mean},
          {"t_cm_mean", m.t_cm_mean}, {"missed_ids", m.missed_ids}, {"false_ids", m.false_ids}, {"per_item", rows}};
}

}  // namespace tlsbim::eval

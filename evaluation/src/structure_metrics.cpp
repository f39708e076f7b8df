#include "tlsbim/evaluation/structure_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "tlsbim/scene/geometry2d.hpp"

namespace tlsbim::eval {
namespace {

constexpr double kMaxAngleDeg = 10.0;   // a model wall farther off is not the same wall
constexpr double kMaxOffset = 0.15;     // m, between the planes at the model wall's middle

double mean_of(const std::vector<WallRow>& rows, double WallRow::*field) {
  if (rows.empty()) return 0.0;
  double s = 0.0;
  for (const auto& r : rows) s += r.*field;
  return s / static_cast<double>(rows.size());
}

}  // namespace

StructureMetrics evaluate_structure(const proc::BuildingModel& model, const sim::Scene& scene) {
  StructureMetrics m;
  const sim::GroundTruth gt = sim::derive_ground_truth(scene);
  m.rooms.gt = scene.rooms.size();
  m.rooms.found = model.rooms.size();
  m.walls.gt = gt.walls.size();
  for (const auto& w : model.walls) {
    if (w.observed) ++m.walls.found;
    else m.unobserved_walls.push_back(w.id);
  }
  m.columns.gt = scene.columns.size();
  m.columns.found = model.columns.size();

  // Rooms: a model room is the ground-truth room its stations stand in.
  std::vector<int> gt_room_of(model.rooms.size(), -1);
  std::vector<bool> gt_room_taken(scene.rooms.size(), false);
  for (std::size_t r = 0; r < model.rooms.size(); ++r) {
    const auto& room = model.rooms[r];
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& p : room.outline) c += p;
    if (!room.outline.empty()) c /= static_cast<double>(room.outline.size());
    int g = scene.room_at(c.x(), c.y());
    if (g < 0 && !room.outline.empty()) g = scene.room_at(room.outline[0].x(), room.outline[0].y());
    if (g >= 0 && !gt_room_taken[static_cast<std::size_t>(g)]) {
      gt_room_taken[static_cast<std::size_t>(g)] = true;
      gt_room_of[r] = g;
      ++m.rooms.matched;
    }
  }
  m.rooms.missed = m.rooms.gt - m.rooms.matched;
  m.rooms.false_positive = m.rooms.found - m.rooms.matched;

  // Walls: candidate pairs in matched rooms, taken greedily by plane offset.
  struct Pair {
    std::size_t model, truth;
    double offset;
  };
  std::vector<Pair> pairs;
  for (std::size_t r = 0; r < model.rooms.size(); ++r) {
    if (gt_room_of[r] < 0) continue;
    for (const int wi : model.rooms[r].walls) {
      const proc::Wall& w = model.walls[static_cast<std::size_t>(wi)];
      if (!w.observed) continue;
      const Eigen::Vector2d n_model = w.plane.head<2>().normalized();
      const Eigen::Vector2d mid = 0.5 * (w.start + w.end);
      for (std::size_t g = 0; g < gt.walls.size(); ++g) {
        const sim::WallFace& t = gt.walls[g];
        if (t.room != gt_room_of[r]) continue;
        const double angle = std::acos(std::clamp(n_model.dot(t.inward_normal), -1.0, 1.0)) * 180.0 / M_PI;
        if (angle > kMaxAngleDeg) continue;
        const double offset = std::abs((mid - t.p0).dot(t.inward_normal));
        if (offset > kMaxOffset) continue;
        const double a = (w.start - t.p0).dot(t.direction), b = (w.end - t.p0).dot(t.direction);
        const double overlap = std::min(t.length, std::max(a, b)) - std::max(0.0, std::min(a, b));
        if (overlap < 0.5 * std::min(t.length, w.width)) continue;
        pairs.push_back({static_cast<std::size_t>(wi), g, offset});
      }
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.offset < b.offset; });
  std::vector<bool> model_used(model.walls.size(), false), gt_used(gt.walls.size(), false);
  for (const Pair& p : pairs) {
    if (model_used[p.model] || gt_used[p.truth]) continue;
    model_used[p.model] = gt_used[p.truth] = true;
    const proc::Wall& w = model.walls[p.model];
    const sim::WallFace& t = gt.walls[p.truth];
    WallRow row;
    row.gt = t.id;
    row.model = w.id;
    row.delta_cm = 100.0 * w.delta;
    const Eigen::Vector2d n_model = w.plane.head<2>().normalized();
    row.alpha_deg = std::acos(std::clamp(n_model.dot(t.inward_normal), -1.0, 1.0)) * 180.0 / M_PI;
    row.dh_cm = 100.0 * std::abs(w.height - (t.ceiling - t.floor));
    row.dw_cm = 100.0 * std::abs(w.width - t.length);
    row.offset_cm = 100.0 * p.offset;
    m.per_wall.push_back(row);
  }
  std::sort(m.per_wall.begin(), m.per_wall.end(), [](const WallRow& a, const WallRow& b) { return a.gt < b.gt; });
  m.walls.matched = m.per_wall.size();
  for (std::size_t g = 0; g < gt.walls.size(); ++g) {
    if (!gt_used[g]) m.missed_walls.push_back(gt.walls[g].id);
  }
  for (std::size_t k = 0; k < model.walls.size(); ++k) {
    if (!model_used[k] && model.walls[k].observed) m.false_walls.push_back(model.walls[k].id);
  }
  m.walls.missed = m.missed_walls.size();
  m.walls.false_positive = m.false_walls.size();
  m.delta_cm_mean = mean_of(m.per_wall, &WallRow::delta_cm);
  m.alpha_deg_mean = mean_of(m.per_wall, &WallRow::alpha_deg);
  m.dh_cm_mean = mean_of(m.per_wall, &WallRow::dh_cm);
  m.dw_cm_mean = mean_of(m.per_wall, &WallRow::dw_cm);

  // Columns: nearest centre within 15 cm, one to one.
  std::vector<bool> column_used(scene.columns.size(), false);
  for (const auto& c : model.columns) {
    int best = -1;
    double best_d = 0.15;
    for (std::size_t g = 0; g < scene.columns.size(); ++g) {
      const double d = (c.center - scene.columns[g].center).norm();
      if (!column_used[g] && d < best_d) {
        best_d = d;
        best = static_cast<int>(g);
      }
    }
    if (best < 0) continue;
    const auto& t = scene.columns[static_cast<std::size_t>(best)];
    column_used[static_cast<std::size_t>(best)] = true;
    ColumnRow row;
    row.gt = t.id;
    row.model = c.id;
    row.center_cm = 100.0 * best_d;
    const bool same_shape = (t.shape == sim::Column::Shape::circle) == (c.shape == proc::Column::Shape::circle);
    if (!same_shape) continue;  // a box found for a round column is not a match
    row.size_cm = t.shape == sim::Column::Shape::circle ? 100.0 * std::abs(c.radius - t.radius)
                                                        : 100.0 * 0.5 * (std::abs(c.size.x() - t.size.x()) + std::abs(c.size.y() - t.size.y()));
    m.per_column.push_back(row);
  }
  m.columns.matched = m.per_column.size();
  m.columns.missed = m.columns.gt - m.columns.matched;
  m.columns.false_positive = m.columns.found - m.columns.matched;
  return m;
}

nlohmann::json rooms_block(const StructureMetrics& m) {
  return {{"gt", m.rooms.gt}, {"found", m.rooms.found}, {"matched", m.rooms.matched}, {"missed", m.rooms.missed},
          {"false", m.rooms.false_positive}};
}

nlohmann::json walls_block(const StructureMetrics& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : m.per_wall) {
    rows.push_back({{"gt", r.gt}, {"model", r.model}, {"delta_cm", r.delta_cm}, {"alpha_deg", r.alpha_deg},
                    {"dh_cm", r.dh_cm}, {"dw_cm", r.dw_cm}, {"offset_cm", r.offset_cm}});
  }
  return {{"gt", m.walls.gt},
          {"found", m.walls.found},
          {"matched", m.walls.matched},
          {"missed", m.walls.missed},
          {"false", m.walls.false_positive},
          {"delta_cm_mean", m.delta_cm_mean},
          {"alpha_deg_mean", m.alpha_deg_mean},
          {"dh_cm_mean", m.dh_cm_mean},
          {"dw_cm_mean", m.dw_cm_mean},
          {"missed_ids", m.missed_walls},
          {"false_ids", m.false_walls},
          {"unobserved_ids", m.unobserved_walls},
          {"per_wall", rows}};
}

nlohmann::json columns_block(const StructureMetrics& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : m.per_column) rows.push_back({{"gt", r.gt}, {"model", r.model}, {"center_cm", r.center_cm}, {"size_cm", r.size_cm}});
  return {{"gt", m.columns.gt}, {"found", m.columns.found}, {"matched", m.columns.matched}, {"missed", m.columns.missed},
          {"false", m.columns.false_positive}, {"per_column", rows}};
}

}  // namespace tlsbim::eval

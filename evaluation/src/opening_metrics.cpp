#include "tlsbim/evaluation/opening_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "tlsbim/processing/openings.hpp"
#include "tlsbim/scene/building.hpp"

namespace tlsbim::eval {
namespace {

struct TrueOpening {
  const sim::Opening* opening = nullptr;
  const sim::WallFace* face = nullptr;
  const sim::WallHole* hole = nullptr;
};

std::string state_of(const sim::Opening& o) {
  if (o.type != sim::OpeningType::door) return "";
  return o.state == sim::DoorState::open ? "open" : "closed";
}

}  // namespace

OpeningMetrics evaluate_openings(const proc::BuildingModel& model, const sim::Scene& scene) {
  OpeningMetrics m;
  const std::vector<sim::WallFace> faces = sim::derive_walls(scene);
  std::vector<TrueOpening> truth;
  for (std::size_t i = 0; i < scene.openings.size(); ++i) {
    const sim::Opening& o = scene.openings[i];
    for (const auto& f : faces) {
      if (scene.rooms[static_cast<std::size_t>(f.room)].id != o.room || f.edge != o.edge) continue;
      for (const auto& h : f.holes) {
        if (h.opening == static_cast<int>(i)) truth.push_back({&o, &f, &h});
      }
    }
  }
  m.gt = truth.size();
  m.found = model.openings.size();
  std::vector<bool> used(model.openings.size(), false);
  for (const TrueOpening& t : truth) {
    const double uc = 0.5 * (t.hole->u0 + t.hole->u1), vc = 0.5 * (t.hole->v0 + t.hole->v1);
    const double w = t.hole->u1 - t.hole->u0, h = t.hole->v1 - t.hole->v0;
    const Eigen::Vector3d centre = t.face->at(uc, vc, 0.0);
    const Eigen::Vector3d normal(t.face->inward_normal.x(), t.face->inward_normal.y(), 0.0);
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_k = used.size();
    for (std::size_t k = 0; k < model.openings.size(); ++k) {
      if (used[k]) continue;
      Eigen::Vector3d d = proc::opening_center(model, model.openings[k]) - centre;
      d -= d.dot(normal) * normal;
      const double along = std::abs(d.head<2>().dot(t.face->direction)), up = std::abs(d.z());
      if (along > 0.5 * w || up > 0.5 * h) continue;
      if (d.norm() < best) {
        best = d.norm();
        best_k = k;
      }
    }
    if (best_k == used.size()) {
      ++m.missed;
      m.missed_ids.push_back(t.opening->id);
      continue;
    }
    used[best_k] = true;
    const proc::Opening& o = model.openings[best_k];
    OpeningRow row;
    row.gt = t.opening->id;
    row.model = o.id;
    row.gt_type = sim::to_string(t.opening->type);
    row.type = proc::to_string(o.type);
    row.gt_state = state_of(*t.opening);
    row.state = o.type == proc::Opening::Type::door ? proc::to_string(o.state) : "";
    row.dc_cm = 100.0 * best;
    row.dw_cm = 100.0 * std::abs(o.width() - w);
    row.dh_cm = 100.0 * std::abs(o.height() - h);
    m.type_wrong += row.gt_type != row.type;
    m.state_wrong += row.gt_state != row.state;
    m.rows.push_back(row);
  }
  m.matched = m.rows.size();
  for (std::size_t k = 0; k < used.size(); ++k) {
    if (!used[k]) m.false_ids.push_back(model.openings[k].id);
  }
  m.false_positive = m.false_ids.size();
  for (const auto& r : m.rows) {
    m.dc_cm_mean += r.dc_cm / static_cast<double>(m.rows.size());
    m.dh_cm_mean += r.dh_cm / static_cast<double>(m.rows.size());
    m.dw_cm_mean += r.dw_cm / static_cast<double>(m.rows.size());
  }
  return m;
}

nlohmann::json openings_block(const OpeningMetrics& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : m.rows) {
    rows.push_back({{"gt", r.gt}, {"model", r.model}, {"gt_type", r.gt_type}, {"type", r.type}, {"gt_state", r.gt_state},
                    {"state", r.state}, {"dc_cm", r.dc_cm}, {"dh_cm", r.dh_cm}, {"dw_cm", r.dw_cm}});
  }
  return {{"gt", m.gt},
          {"found", m.found},
          {"matched", m.matched},
          {"missed", m.missed},
          {"false", m.false_positive},
          {"type_wrong", m.type_wrong},
          {"state_wrong", m.state_wrong},
          {"dc_cm_mean", m.dc_cm_mean},
          {"dh_cm_mean", m.dh_cm_mean},
          {"dw_cm_mean", m.dw_cm_mean},
          {"missed_ids", m.missed_ids},
          {"false_ids", m.false_ids},
          {"per_opening", rows}};
}

}  // namespace tlsbim::eval

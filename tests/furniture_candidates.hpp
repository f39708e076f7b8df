// The FM records a simulated site implies (the demo writes the same into DIR/site.fmdb) as the
// recognisers' candidates: every tagged item of the scene, in every room of the model.
#pragma once

#include <string>
#include <vector>

#include "tlsbim/fmdb/records.hpp"
#include "tlsbim/furniture/candidates.hpp"
#include "tlsbim/processing/model.hpp"
#include "tlsbim/scene/scene.hpp"
#include "tlsbim/scene/scene_mesh.hpp"

namespace tlsbim::test {

inline fmdb::ModelRecord record_of(const std::string& name, const sim::FurnitureModel& m) {
  fmdb::ModelRecord r;
  r.name = name;
  r.cls = sim::to_string(m.cls);
  auto& g = r.geometry;
  switch (m.cls) {
    case sim::FurnitureClass::table: g.length = m.top.x(); g.width = m.top.y(); g.thickness = m.top.z(); g.height = m.height; g.legs = m.legs; g.leg = m.leg; break;
    case sim::FurnitureClass::chair: g.pattern = m.continuous ? "continuous" : "discrete"; g.seat_length = m.seat.x(); g.seat_width = m.seat.y();
      g.seat_height = m.seat_height; g.back_height = m.back_height; g.legs = m.legs; g.leg = m.leg; g.arms = m.arms; g.arm_length = m.arm_length; break;
    case sim::FurnitureClass::wardrobe: g.length = m.size.x(); g.width = m.size.y(); g.height = m.size.z(); break;
    case sim::FurnitureClass::basket: g.section = m.round_section ? "circle" : "box"; g.radius = m.radius; g.length = m.section.x();
      g.width = m.section.y(); g.height = m.height; break;
  }
  r.mesh = sim::make_furniture_mesh(m);
  return r;
}

inline std::vector<furn::Candidate> candidates_of(const sim::Scene& scene, const proc::BuildingModel& model) {
  std::vector<furn::Candidate> out;
  for (const auto& f : scene.furniture) {
    furn::Candidate c;
    c.item = {f.fm_id, f.tag, sim::to_string(scene.catalog.at(f.model).cls), f.model, f.room, "in use"};
    c.model = record_of(f.model, scene.catalog.at(f.model));
    for (const auto& r : model.rooms) c.rooms.push_back(r.id);
    out.push_back(c);
  }
  return out;
}

}  // namespace tlsbim::test

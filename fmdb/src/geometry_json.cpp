#include "geometry_json.hpp"

#include <cmath>

namespace tlsbim::fmdb {
namespace {

// Number fields of Geometry, by their JSON names.
struct NumberField {
  const char* key;
  double Geometry::*field;
};
constexpr NumberField kNumbers[] = {
    {"length", &Geometry::length},         {"width", &Geometry::width},           {"height", &Geometry::height},
    {"thickness", &Geometry::thickness},   {"leg", &Geometry::leg},               {"arm_length", &Geometry::arm_length},
    {"seat_length", &Geometry::seat_length}, {"seat_width", &Geometry::seat_width}, {"seat_height", &Geometry::seat_height},
    {"back_height", &Geometry::back_height}, {"radius", &Geometry::radius},
};

}  // namespace

nlohmann::json geometry_to_json(const Geometry& g) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& f : kNumbers) {
    if (g.*f.field != 0.0) j[f.key] = g.*f.field;
  }
  if (g.legs) j["legs"] = g.legs;
  if (g.arms) j["arms"] = g.arms;
  if (!g.pattern.empty()) j["pattern"] = g.pattern;
  if (!g.section.empty()) j["section"] = g.section;
  return j;
}

Result<Geometry> geometry_from_json(const nlohmann::json& j, const std::string& who) {
  if (!j.is_object()) return make_error(Errc::invalid_data, who + ": geometry is not an object");
  Geometry g;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& key = it.key();
    const auto* f = std::find_if(std::begin(kNumbers), std::end(kNumbers), [&](const NumberField& n) { return key == n.key; });
    if (f != std::end(kNumbers)) {
      if (!it->is_number() || !std::isfinite(it->get<double>()) || it->get<double>() < 0) {
        return make_error(Errc::invalid_data, who + ": geometry." + key + " must be a non-negative number (metres)");
      }
      g.*f->field = it->get<double>();
    } else if (key == "legs" || key == "arms") {
      if (!it->is_number_integer() || it->get<long long>() < 0 || it->get<long long>() > 64) {
        return make_error(Errc::invalid_data, who + ": geometry." + key + " must be a whole number 0..64");
      }
      (key == "legs" ? g.legs : g.arms) = static_cast<int>(it->get<long long>());
    } else if (key == "pattern" || key == "section") {
      if (!it->is_string()) return make_error(Errc::invalid_data, who + ": geometry." + key + " must be text");
      (key == "pattern" ? g.pattern : g.section) = it->get<std::string>();
    } else {
      return make_error(Errc::invalid_data, who + ": geometry has an unknown key '" + key + "'");
    }
  }
  return g;
}

nlohmann::json mesh_to_json(const TriangleMesh& m) {
  nlohmann::json v = nlohmann::json::array(), t = nlohmann::json::array();
  for (const auto& p : m.vertices) v.push_back({p.x(), p.y(), p.z()});
  for (const auto& f : m.triangles) t.push_back({f[0], f[1], f[2]});
  return {{"vertices", v}, {"triangles", t}};
}

Result<TriangleMesh> mesh_from_json(const nlohmann::json& j, const std::string& who) {
  if (!j.is_object() || !j.contains("vertices") || !j.contains("triangles") || !j["vertices"].is_array() || !j["triangles"].is_array()) {
    return make_error(Errc::invalid_data, who + ": mesh needs 'vertices' and 'triangles' lists");
  }
  TriangleMesh m;
  for (std::size_t i = 0; i < j["vertices"].size(); ++i) {
    const auto& p = j["vertices"][i];
    if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() || !p[2].is_number()) {
      return make_error(Errc::invalid_data, who + ": mesh.vertices[" + std::to_string(i) + "] is not [x, y, z]");
    }
    m.vertices.emplace_back(p[0].get<float>(), p[1].get<float>(), p[2].get<float>());
    if (!m.vertices.back().allFinite()) return make_error(Errc::invalid_data, who + ": mesh.vertices[" + std::to_string(i) + "] is not a number");
  }
  for (std::size_t i = 0; i < j["triangles"].size(); ++i) {
    const auto& t = j["triangles"][i];
    bool ok = t.is_array() && t.size() == 3;
    for (std::size_t k = 0; ok && k < 3; ++k) ok = t[k].is_number_integer() && t[k].get<long long>() >= 0 && t[k].get<long long>() < static_cast<long long>(m.vertices.size());
    if (!ok) return make_error(Errc::invalid_data, who + ": mesh.triangles[" + std::to_string(i) + "] does not name three of its " + std::to_string(m.vertices.size()) + " vertices");
    m.triangles.emplace_back(t[0].get<int>(), t[1].get<int>(), t[2].get<int>());
    m.materials.push_back(0);
  }
  if (m.triangles.empty()) return make_error(Errc::invalid_data, who + ": mesh has no triangles");
  return m;
}

}  // namespace tlsbim::fmdb

#include "tlsbim/simulators/rfid/rfid_field.hpp"

#include <cmath>

#include "tlsbim/common/random.hpp"

namespace tlsbim::sim {
namespace {

// Parameters (t along a->b, s along p->q) where the two segments cross; false if they do not.
bool crossing(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p, const Eigen::Vector2d& q, double& t, double& s) {
  const Eigen::Vector2d r = b - a, e = q - p;
  const double den = r.x() * e.y() - r.y() * e.x();
  if (std::abs(den) < 1e-12) return false;  // parallel: grazing a wall face is not crossing it
  const Eigen::Vector2d ap = p - a;
  t = (ap.x() * e.y() - ap.y() * e.x()) / den;
  s = (ap.x() * r.y() - ap.y() * r.x()) / den;
  return t >= 0.0 && t <= 1.0 && s >= 0.0 && s <= 1.0;
}

bool lets_radio_through(const Opening& o) {
  return o.type == OpeningType::passage || (o.type == OpeningType::door && o.state == DoorState::open);
}

}  // namespace

RfidField::RfidField(const Scene& scene, RfidFieldConfig config)
    : openings_(scene.openings), walls_(derive_walls(scene)), model_(scene.rfid), config_(config) {
  if (config_.seed == 0) config_.seed = scene.seed;
  for (const auto& item : scene.furniture) {
    if (item.tag.empty()) continue;
    const Room* room = scene.find_room(item.room);
    const double floor = room != nullptr ? room->floor : 0.0;
    tags_.push_back({item.tag, item.fm_id, Eigen::Vector3d(item.x, item.y, floor + config_.tag_height)});
  }
}

int RfidField::walls_crossed(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  std::vector<char> crossed(walls_.size(), 0);
  for (std::size_t i = 0; i < walls_.size(); ++i) {
    const WallFace& w = walls_[i];
    double t = 0.0, s = 0.0;
    if (!crossing(a.head<2>(), b.head<2>(), w.p0, w.p1, t, s)) continue;
    const double u = s * w.length;
    const double v = a.z() + t * (b.z() - a.z()) - w.floor;
    bool through_hole = false;
    for (const auto& h : w.holes) {
      if (h.opening < 0 || static_cast<std::size_t>(h.opening) >= openings_.size()) continue;
      if (u >= h.u0 && u <= h.u1 && v >= h.v0 && v <= h.v1 && lets_radio_through(openings_[static_cast<std::size_t>(h.opening)])) through_hole = true;
    }
    crossed[i] = through_hole ? 0 : 1;
  }
  int count = 0;
  for (std::size_t i = 0; i < walls_.size(); ++i) {
    if (!crossed[i]) continue;
    bool counted_with_neighbour = false;  // both faces of one wall count once
    for (const int j : walls_[i].neighbours) {
      if (j >= 0 && static_cast<std::size_t>(j) < i && crossed[static_cast<std::size_t>(j)]) counted_with_neighbour = true;
    }
    if (!counted_with_neighbour) ++count;
  }
  return count;
}

std::vector<TagLink> RfidField::links(const Eigen::Isometry3d& T_world_base) const {
  const Eigen::Vector3d antenna = T_world_base * config_.antenna_in_base;
  const double n = config_.path_loss_exponent;
  std::vector<TagLink> out;
  out.reserve(tags_.size());
  for (const auto& tag : tags_) {
    TagLink l;
    l.tag = tag.id;
    l.fm_id = tag.fm_id;
    l.distance = (tag.position - antenna).norm();
    l.walls = walls_crossed(antenna, tag.position);
    const double wall_db = l.walls * model_.wall_attenuation_db;
    // The wall loss expressed as extra distance in the same path-loss law.
    l.effective_distance = l.distance * std::pow(10.0, wall_db / (10.0 * n));
    const double z = (l.effective_distance - model_.read_range) / std::max(1e-6, config_.detection_softness_m);
    l.detection_probability = z > 40.0 ? 0.0 : 1.0 / (1.0 + std::exp(z));
    l.mean_rssi_dbm = config_.rssi_at_1m_dbm - 10.0 * n * std::log10(std::max(0.1, l.distance)) - wall_db;
    out.push_back(std::move(l));
  }
  return out;
}

std::vector<TagObservation> RfidField::read(const Eigen::Isometry3d& T_world_base, std::uint64_t round) const {
  std::vector<TagObservation> out;
  const auto all = links(T_world_base);
  for (std::size_t i = 0; i < all.size(); ++i) {
    Rng rng(derive_seed(config_.seed, 0x5F1D0000ull + round, i + 1));
    if (rng.uniform() >= all[i].detection_probability) continue;
    out.push_back({all[i].tag, all[i].mean_rssi_dbm + config_.shadowing_sigma_db * rng.normal(), 1});
  }
  return out;
}

}  // namespace tlsbim::sim

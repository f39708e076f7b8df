#include "tlsbim/evaluation/registration_metrics.hpp"

#include <algorithm>
#include <string>

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/json_fields.hpp"
#include "tlsbim/common/pose_json.hpp"

namespace tlsbim::eval {

Result<std::vector<std::optional<Pose>>> read_station_poses(const std::filesystem::path& path) {
  auto doc = read_json(path);
  if (!doc) return std::move(doc).error();
  auto f = JsonFields::of(*doc, path.string());
  if (!f) return std::move(f).error();
  const std::string& where = f->where();
  if (auto format = f->string("format"); !format || *format != "tlsbim-poses/1") {
    return make_error(Errc::invalid_data, where + ": not a tlsbim-poses/1 file");
  }
  if (!f->has("stations") || !(*doc)["stations"].is_array()) return make_error(Errc::invalid_data, where + ": no 'stations' array");
  const nlohmann::json& stations = (*doc)["stations"];
  std::vector<std::optional<Pose>> poses(stations.size());
  for (std::size_t k = 0; k < stations.size(); ++k) {
    const nlohmann::json& s = stations[k];
    auto station = JsonFields::of(s, where + ": stations[" + std::to_string(k) + "]");
    if (!station) return std::move(station).error();
    auto index = station->integer("index", 0, static_cast<long long>(poses.size()) - 1);
    if (!index) return std::move(index).error();
    const std::string& element = station->where();
    if (s.contains("registered") && s["registered"].is_boolean() && !s["registered"].get<bool>()) continue;
    auto T = pose_from_json(s, "T_world_scan", element);
    if (!T) return std::move(T).error();
    poses[static_cast<std::size_t>(*index)] = *T;
  }
  return poses;
}

Pose truth_from_estimate(const Pose& T_world_anchor_est, const Pose& T_world_anchor_true) {
  return T_world_anchor_true * T_world_anchor_est.inverse();
}

Result<RegistrationMetrics> evaluate_registration(const std::vector<std::optional<Pose>>& estimated, const std::vector<Pose>& truth,
                                                  int anchor) {
  if (estimated.size() != truth.size()) {
    return make_error(Errc::invalid_argument, "registration metrics: " + std::to_string(estimated.size()) + " estimated stations but " +
                                                  std::to_string(truth.size()) + " true ones");
  }
  RegistrationMetrics m;
  m.stations = static_cast<int>(truth.size());
  if (anchor < 0) {
    const auto first = std::find_if(estimated.begin(), estimated.end(), [](const auto& p) { return p.has_value(); });
    anchor = first == estimated.end() ? -1 : static_cast<int>(first - estimated.begin());
  }
  if (anchor >= 0 && (static_cast<std::size_t>(anchor) >= estimated.size() || !estimated[static_cast<std::size_t>(anchor)])) {
    return make_error(Errc::invalid_argument, "registration metrics: anchor station " + std::to_string(anchor) + " is not registered");
  }
  m.anchor = anchor;
  const Pose T_truth_est = anchor >= 0 ? truth_from_estimate(*estimated[static_cast<std::size_t>(anchor)], truth[static_cast<std::size_t>(anchor)])
                                       : Pose::Identity();
  double rot_sum = 0.0, trans_sum = 0.0;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    StationPoseError e;
    e.index = static_cast<int>(k);
    if (estimated[k]) {
      const Pose T = T_truth_est * *estimated[k];
      e.registered = true;
      e.rot_err_deg = rad_to_deg(rotation_angle_between(T, truth[k]));
      e.trans_err_mm = (T.translation() - truth[k].translation()).norm() * 1e3;
      ++m.registered;
      rot_sum += e.rot_err_deg;
      trans_sum += e.trans_err_mm;
      m.rot_err_deg_max = std::max(m.rot_err_deg_max, e.rot_err_deg);
      m.trans_err_mm_max = std::max(m.trans_err_mm_max, e.trans_err_mm);
    }
    m.per_station.push_back(e);
  }
  if (m.registered > 0) {
    m.rot_err_deg_mean = rot_sum / m.registered;
    m.trans_err_mm_mean = trans_sum / m.registered;
  }
  return m;
}

nlohmann::json to_json(const RegistrationMetrics& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& e : m.per_station) {
    nlohmann::json row = {{"index", e.index}, {"registered", e.registered}};
    if (e.registered) {
      row["rot_err_deg"] = e.rot_err_deg;
      row["trans_err_mm"] = e.trans_err_mm;
    }
    rows.push_back(std::move(row));
  }
  return {{"stations", m.stations},
          {"registered", m.registered},
          {"anchor", m.anchor},
          {"rot_err_deg_max", m.rot_err_deg_max},
          {"trans_err_mm_max", m.trans_err_mm_max},
          {"rot_err_deg_mean", m.rot_err_deg_mean},
          {"trans_err_mm_mean", m.trans_err_mm_mean},
          {"per_station", rows}};
}

}  // namespace tlsbim::eval

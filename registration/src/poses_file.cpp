#include "tlsbim/registration/poses_file.hpp"

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pose_json.hpp"

namespace tlsbim::reg {
namespace {

nlohmann::json matrix_json(const Matrix6d& m) {
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) a.push_back(m(r, c));
  }
  return a;
}

nlohmann::json edge_json(const OverlapEdge& e) {
  return {{"from", e.from},
          {"to", e.to},
          {"converged", e.icp.converged},
          {"iterations", e.icp.iterations},
          {"inliers", e.icp.inliers},
          {"rmse", e.icp.rmse},
          {"overlap", e.icp.overlap},
          {"condition", e.icp.condition},
          {"free_space_violation", e.free_space_violation},
          {"method", e.method},
          {"T_from_to", pose_to_json(e.icp.T_target_source)}};
}

}  // namespace

nlohmann::json poses_to_json(const SessionRegistration& registration, const std::string& scene, double voxel_size) {
  nlohmann::json stations = nlohmann::json::array();
  for (const StationResult& s : registration.stations) {
    nlohmann::json j = {{"index", s.index}, {"registered", s.registered}, {"verified", s.registered}, {"points", s.points}};
    if (s.placed) j["T_world_scan"] = pose_to_json(s.T_world_scan);
    if (s.registered) {
      j["verification"] = s.verification;
    } else {
      j["reason"] = s.reason;
    }
    j["T_world_scan_prior"] = pose_to_json(s.T_world_scan_prior);
    const ScanReport& r = s.scan;
    nlohmann::json scan = {{"input_points", r.input_points},     {"non_finite", r.non_finite},
                           {"near_range", r.near_range},         {"mixed_pixels", r.mixed_pixels}, {"kept_points", r.kept_points},
                           {"level_source", to_string(r.level_source)}, {"tilt_deg", r.tilt_deg},
                           {"range_noise_mm", r.range_noise_mm}, {"angular_step_deg", r.angular_step_deg},
                           {"median_range_m", r.median_range_m}, {"notes", r.notes}};
    if (r.level_disagreement_deg) scan["level_disagreement_deg"] = *r.level_disagreement_deg;
    j["scan"] = std::move(scan);
    stations.push_back(std::move(j));
  }
  nlohmann::json edges = nlohmann::json::array();
  for (const EdgeResult& e : registration.edges) {
    nlohmann::json j = edge_json(e.edge);
    j["residual_rot_deg"] = e.residual.rotation_deg;
    j["residual_trans_mm"] = e.residual.translation_mm;
    j["chi2"] = e.residual.chi2;
    j["kept"] = e.residual.kept;
    j["information"] = matrix_json(e.edge.icp.information);
    edges.push_back(std::move(j));
  }
  nlohmann::json rejected = nlohmann::json::array();
  for (const OverlapEdge& e : registration.rejected) {
    nlohmann::json j = edge_json(e);
    j["reason"] = e.reason;
    rejected.push_back(std::move(j));
  }
  return {{"format", "tlsbim-poses/1"},
          {"source", "registration"},
          {"scene", scene},
          {"anchor", registration.anchor},
          {"stations", stations},
          {"edges", edges},
          {"rejected_pairs", rejected},
          {"pose_graph",
           {{"solves", registration.graph.solves},
            {"iterations", registration.graph.iterations},
            {"initial_cost", registration.graph.initial_cost},
            {"final_cost", registration.graph.final_cost}}},
          {"data",
           {{"typical_range_m", registration.data.typical_range_m},
            {"range_noise_mm", 1e3 * registration.data.range_noise_m},
            {"noise_at_zero_mm", 1e3 * registration.data.noise_at_zero_m},
            {"noise_mm_per_m", 1e3 * registration.data.noise_per_m},
            {"angular_step_deg", rad_to_deg(registration.data.angular_step_rad)},
            {"thresholds", registration.thresholds.summary}}},
          {"notes", registration.notes},
          {"voxel_size", voxel_size},
          {"seconds", registration.seconds}};
}

Status write_poses(const std::filesystem::path& path, const SessionRegistration& registration, const std::string& scene,
                   double voxel_size) {
  return write_json(path, poses_to_json(registration, scene, voxel_size));
}

}  // namespace tlsbim::reg

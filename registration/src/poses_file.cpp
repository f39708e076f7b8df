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
          {"T_from_to", pose_to_json(e.icp.T_target_source)}};
}

}  // namespace

nlohmann::json poses_to_json(const SessionRegistration& registration, const std::string& scene, double voxel_size) {
  nlohmann::json stations = nlohmann::json::array();
  for (const StationResult& s : registration.stations) {
    nlohmann::json j = {{"index", s.index}, {"registered", s.registered}, {"points", s.points}};
    if (s.registered) {
      j["T_world_scan"] = pose_to_json(s.T_world_scan);
    } else {
      j["reason"] = s.reason;
    }
    j["T_world_scan_prior"] = pose_to_json(s.T_world_scan_prior);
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
          {"voxel_size", voxel_size},
          {"seconds", registration.seconds}};
}

Status write_poses(const std::filesystem::path& path, const SessionRegistration& registration, const std::string& scene,
                   double voxel_size) {
  return write_json(path, poses_to_json(registration, scene, voxel_size));
}

}  // namespace tlsbim::reg

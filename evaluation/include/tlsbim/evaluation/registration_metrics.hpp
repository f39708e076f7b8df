// Registration against ground truth (metrics.json's "registration" block): per station the
// rotation error (deg) and translation error (mm) of the registered T_world_scan.
//
// The registration's world frame is its anchor station's odometry prior, not the building's
// frame, so the estimate is first carried into the truth's frame by the anchor:
// T_truth_est = T_world_anchor_true * T_world_anchor_est^-1. The errors are then those of
// every station relative to the anchor, which is what registration determines.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/pose.hpp"

namespace tlsbim::eval {

struct StationPoseError {
  int index = 0;
  bool registered = false;
  double rot_err_deg = 0.0;
  double trans_err_mm = 0.0;
};

struct RegistrationMetrics {
  int stations = 0;
  int registered = 0;
  int anchor = -1;
  double rot_err_deg_max = 0.0, trans_err_mm_max = 0.0;
  double rot_err_deg_mean = 0.0, trans_err_mm_mean = 0.0;  // over registered stations
  std::vector<StationPoseError> per_station;
};

// T_world_scan per station of a tlsbim-poses/1 file (ground truth or registration); nullopt
// for a station registration left unregistered. Index i of the result is station index i.
Result<std::vector<std::optional<Pose>>> read_station_poses(const std::filesystem::path& path);

// Errors of `estimated` against `truth`, aligned at `anchor` (the first registered station
// when negative). Fails when the lists differ in length or the anchor is not registered.
Result<RegistrationMetrics> evaluate_registration(const std::vector<std::optional<Pose>>& estimated, const std::vector<Pose>& truth,
                                                  int anchor = -1);

// The transform that carries the registration's world frame into the truth's (see above).
Pose truth_from_estimate(const Pose& T_world_anchor_est, const Pose& T_world_anchor_true);

nlohmann::json to_json(const RegistrationMetrics& metrics);

}  // namespace tlsbim::eval

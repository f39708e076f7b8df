// Registration thresholds from what the scans measure, not from the simulator's defaults.
// The range noise sigma(r) and the angular spacing of each scan (surface_statistics.hpp)
// give, at the session's typical range r:
//   spacing s = r * step, points per finest voxel n = max(1, (v / s)^2),
//   noise of a voxel centroid sigma_c = sigma(r) / sqrt(n), of a matched pair sigma_p = sqrt(2) sigma_c;
// and from those
//   finest voxel v        = clamp(max(3 cm, 0.8 s, 3 sigma(r)), 3 cm, 12 cm) (normals need neighbours, noise needs averaging),
//   finest kernel k       = max(4 mm, sigma_p) (Geman-McClure scale; inliers |r| <= 3k: a scale at the pair's
//                           noise keeps the returns a mixed pixel leaves behind an edge from pulling),
//   finest correspondence = max(6 cm, 2 v, 3 k),
//   convergence           = an update below max(1e-5 m, 0.005 sigma_p) (and that over 2 m in rotation),
//   edge RMSE limit       = max(15 mm, 2.5 sigma_p),
//   free-space tolerance  = max(10 cm, 4 sqrt(2) sigma(range)) + 2 % of the range,
//   range-image cell      = max(0.5 deg, 2 steps),
//   normal neighbours     = clamp(8 + 4 log2(sigma_p / 1.15 mm), 8, 16),
//   merged-cloud voxel    = clamp(sigma(r), 1 cm, 3 cm),
//   pose-graph floor      = the default floor (0.007 deg, 0.2 mm, measured at sigma_p 1.15 mm) times
//                           max(1, sigma_p / 1.15 mm), and the residual an edge may be dropped for likewise.
// Default density and noise (0.2 deg, 2 mm) give back the levels the defaults hold.
#pragma once

#include <string>
#include <vector>

#include "tlsbim/common/surface_statistics.hpp"
#include "tlsbim/registration/icp.hpp"
#include "tlsbim/registration/overlap_graph.hpp"
#include "tlsbim/registration/pose_graph.hpp"

namespace tlsbim::reg {

// The session's scans summarised: medians over the stations that measured planar patches.
struct SessionDataProfile {
  std::size_t stations = 0;         // that measured anything
  double typical_range_m = 3.0;
  double range_noise_m = 0.002;     // sigma at the typical range
  double noise_at_zero_m = 0.002, noise_per_m = 0.0;
  double angular_step_rad = 0.0035;
  double spacing_m() const { return typical_range_m * angular_step_rad; }
  double range_noise_at(double r) const { return noise_at_zero_m + noise_per_m * r; }
};

SessionDataProfile summarise(const std::vector<SurfaceStatistics>& per_station);

struct DataThresholds {
  IcpConfig icp;              // levels, kernels, correspondence bounds, convergence
  OverlapConfig overlap;      // RMSE limit, free-space tolerances, range-image cell
  PoseGraphConfig graph;      // the information floor and the drop thresholds
  double merge_voxel_m = 0.01;
  double pair_sigma_m = 0.0;  // sigma_p at the finest level
  std::string summary;        // one line for the log and poses.json
};

// `base` supplies everything the data does not decide (gates, overlaps, searches).
DataThresholds derive_thresholds(const SessionDataProfile& data, const IcpConfig& base_icp, const OverlapConfig& base_overlap,
                                 const PoseGraphConfig& base_graph = {});

}  // namespace tlsbim::reg

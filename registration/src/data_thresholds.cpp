#include "tlsbim/registration/data_thresholds.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "tlsbim/common/pose.hpp"

namespace tlsbim::reg {
namespace {

double median(std::vector<double> v, double fallback) {
  if (v.empty()) return fallback;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

SessionDataProfile summarise(const std::vector<SurfaceStatistics>& per_station) {
  SessionDataProfile p;
  std::vector<double> range, a, b, step;
  for (const auto& s : per_station) {
    if (!s.measured() || !(s.angular_step_rad > 0.0)) continue;
    range.push_back(s.median_range_m);
    a.push_back(s.noise_at_zero_m);
    b.push_back(s.noise_per_m);
    step.push_back(s.angular_step_rad);
  }
  p.stations = range.size();
  if (p.stations == 0) return p;
  p.typical_range_m = median(range, p.typical_range_m);
  p.noise_at_zero_m = median(a, p.noise_at_zero_m);
  p.noise_per_m = median(b, p.noise_per_m);
  p.angular_step_rad = median(step, p.angular_step_rad);
  p.range_noise_m = p.range_noise_at(p.typical_range_m);
  return p;
}

DataThresholds derive_thresholds(const SessionDataProfile& d, const IcpConfig& base_icp, const OverlapConfig& base_overlap,
                                 const PoseGraphConfig& base_graph) {
  DataThresholds t;
  t.icp = base_icp;
  t.overlap = base_overlap;
  t.graph = base_graph;
  const double sigma = std::max(d.range_noise_m, 1e-4);
  const double spacing = std::max(d.spacing_m(), 1e-3);
  const double v = std::clamp(std::max({0.03, 0.8 * spacing, 3.0 * sigma}), 0.03, 0.12);
  const double per_voxel = std::max(1.0, (v / spacing) * (v / spacing));
  const double sigma_c = sigma / std::sqrt(per_voxel);
  const double sigma_p = std::sqrt(2.0) * sigma_c;
  const double k = std::max(0.004, sigma_p);
  t.pair_sigma_m = sigma_p;

  // Four levels, coarse to fine; the coarser ones keep their reach and grow with the finest.
  const std::vector<IcpLevel> defaults = {{0.30, 1.00, 0.15, 30, 4000}, {0.12, 0.40, 0.05, 25, 8000}, {0.05, 0.15, 0.02, 20, 15000},
                                          {0.03, 0.06, 0.004, 100, 60000}};
  t.icp.levels = defaults;
  IcpLevel& fine = t.icp.levels[3];
  fine.voxel_size = v;
  fine.kernel_scale_m = k;
  fine.max_correspondence_m = std::max({0.06, 2.0 * v, 3.0 * k});
  IcpLevel& mid = t.icp.levels[2];
  mid.voxel_size = std::max(mid.voxel_size, 1.6 * v);
  mid.kernel_scale_m = std::max(mid.kernel_scale_m, 1.5 * k);
  mid.max_correspondence_m = std::max({mid.max_correspondence_m, 2.0 * mid.voxel_size, 3.0 * mid.kernel_scale_m});
  IcpLevel& coarse = t.icp.levels[1];
  coarse.voxel_size = std::max(coarse.voxel_size, 2.4 * v);
  coarse.kernel_scale_m = std::max(coarse.kernel_scale_m, 2.0 * k);
  coarse.max_correspondence_m = std::max(coarse.max_correspondence_m, 3.0 * coarse.voxel_size);
  IcpLevel& coarsest = t.icp.levels[0];
  coarsest.voxel_size = std::max(coarsest.voxel_size, 4.0 * v);
  coarsest.max_correspondence_m = std::max(coarsest.max_correspondence_m, 3.0 * coarsest.voxel_size);
  t.icp.angular_step_rad = d.angular_step_rad;
  // A normal's tilt from noise falls as the square root of the neighbours PCA sees: noisy
  // scans take more of them (8 at the default noise, up to 16).
  t.icp.normals.neighbours = static_cast<int>(std::clamp(std::lround(8.0 + 4.0 * std::log2(std::max(1.0, sigma_p / 0.00115))), 8L, 16L));
  t.icp.converged_translation_m = std::max(base_icp.converged_translation_m, 0.005 * sigma_p);
  t.icp.converged_rotation_rad = std::max(base_icp.converged_rotation_rad, t.icp.converged_translation_m / 2.0);

  t.overlap.max_rmse_m = std::max(base_overlap.max_rmse_m, 2.5 * sigma_p);
  t.overlap.free_space_tolerance_m = std::max(base_overlap.free_space_tolerance_m, 4.0 * std::sqrt(2.0) * sigma);
  t.overlap.free_space_noise_per_m = 4.0 * std::sqrt(2.0) * d.noise_per_m;
  t.overlap.range_image_step_deg = std::max(0.5, 2.0 * rad_to_deg(d.angular_step_rad));
  t.merge_voxel_m = std::clamp(sigma, 0.01, 0.03);
  // The systematic error of a pair grows with the noise it was matched at.
  constexpr double kDefaultPairSigma = 0.00115;
  const double scale = std::max(1.0, sigma_p / kDefaultPairSigma);
  t.graph.floor_rotation_deg = base_graph.floor_rotation_deg * scale;
  t.graph.floor_translation_m = base_graph.floor_translation_m * scale;
  t.graph.drop_min_rotation_deg = base_graph.drop_min_rotation_deg * scale;
  t.graph.drop_min_translation_m = base_graph.drop_min_translation_m * scale;

  char buf[400];
  std::snprintf(buf, sizeof buf,
                "range noise %.1f mm at %.1f m (%.1f mm + %.2f mm/m), angular step %.3f deg (%.1f mm at %.1f m): finest voxel %.1f cm, "
                "kernel %.1f mm, pair sigma %.1f mm, RMSE limit %.1f mm, free-space tolerance %.0f mm + %.0f %%, merge voxel %.1f cm, "
                "pose-graph floor %.3f deg / %.1f mm",
                1e3 * sigma, d.typical_range_m, 1e3 * d.noise_at_zero_m, 1e3 * d.noise_per_m, rad_to_deg(d.angular_step_rad),
                1e3 * spacing, d.typical_range_m, 100.0 * v, 1e3 * k, 1e3 * sigma_p, 1e3 * t.overlap.max_rmse_m,
                1e3 * t.overlap.free_space_tolerance_m, 100.0 * t.overlap.free_space_tolerance_rel, 100.0 * t.merge_voxel_m,
                t.graph.floor_rotation_deg, 1e3 * t.graph.floor_translation_m);
  t.summary = buf;
  return t;
}

}  // namespace tlsbim::reg

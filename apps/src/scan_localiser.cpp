#include "scan_localiser.hpp"

#include <algorithm>
#include <vector>

#include "tlsbim/common/log.hpp"
#include "tlsbim/common/surface_statistics.hpp"
#include "tlsbim/registration/data_thresholds.hpp"
#include "tlsbim/registration/icp.hpp"

namespace tlsbim::app {

struct ScanLocaliser::Impl {
  ScanLocaliserConfig config;
  reg::IcpConfig icp;
  bool sized = false;  // levels, kernels and convergence from the first scan's noise and spacing
  struct Placed {
    int station;
    Pose T_world_scan;
    reg::ScanPyramid pyramid;
  };
  std::vector<Placed> placed;
};

namespace {

// Navigation needs centimetres, not the registration's millimetres: all levels but the finest.
reg::IcpConfig navigation_icp(reg::IcpConfig icp, int threads) {
  if (icp.levels.size() > 1) icp.levels.pop_back();
  icp.yaw_search_deg = 20.0;  // about 3 sigma of the heading drift over a 6 m leg
  icp.yaw_search_step_deg = 5.0;
  icp.gate_m = 1.0;
  icp.gate_rel = 0.1;
  icp.threads = threads;
  icp.normals.threads = threads;
  return icp;
}

}  // namespace

ScanLocaliser::ScanLocaliser(ScanLocaliserConfig config) : impl_(std::make_unique<Impl>()) {
  impl_->config = config;
  impl_->icp = navigation_icp(reg::IcpConfig{}, config.threads);
}

ScanLocaliser::~ScanLocaliser() = default;

std::optional<Pose> ScanLocaliser::place(int station, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior) {
  if (!impl_->sized) {
    // A scan at 1 deg steps has 5 cm between points at 3 m: the default levels (made for
    // 0.2 deg) find too few neighbours for normals and never settle. Size them as the
    // registration does, from what the first scan measures.
    const SurfaceStatistics stats = measure_surfaces(cloud_scanner.points, Eigen::Vector3f::Zero());
    if (stats.measured()) {
      const reg::DataThresholds t = reg::derive_thresholds(reg::summarise({stats}), reg::IcpConfig{}, reg::OverlapConfig{});
      impl_->icp = navigation_icp(t.icp, impl_->config.threads);
      impl_->sized = true;
      spdlog::debug("localisation: {}", t.summary);
    }
  }
  auto pyramid = reg::build_pyramid(cloud_scanner, impl_->icp);
  if (!pyramid) {
    spdlog::warn("station {}: cannot localise from its scan: {}", station, pyramid.error().message);
    return std::nullopt;
  }
  if (impl_->placed.empty()) {
    impl_->placed.push_back({station, T_world_scan_prior, std::move(pyramid).value()});
    return std::nullopt;
  }
  std::vector<std::size_t> order(impl_->placed.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  const auto distance = [&](std::size_t k) {
    return (impl_->placed[k].T_world_scan.translation() - T_world_scan_prior.translation()).head<2>().norm();
  };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return distance(a) < distance(b); });
  const std::size_t tries = std::min<std::size_t>(order.size(), static_cast<std::size_t>(impl_->config.references));
  for (std::size_t t = 0; t < tries; ++t) {
    const Impl::Placed& ref = impl_->placed[order[t]];
    if (distance(order[t]) > impl_->config.max_distance_m) break;
    auto r = reg::align(ref.pyramid, pyramid.value(), ref.T_world_scan.inverse() * T_world_scan_prior, impl_->icp);
    if (!r || !r->converged || r->overlap < impl_->config.min_overlap) {
      spdlog::debug("station {}: not placed against station {}: {}", station, ref.station,
                    !r ? r.error().message : (r->converged ? "overlap " + std::to_string(r->overlap) : r->message));
      continue;
    }
    const Pose T_world_scan = reg::orthonormalised(ref.T_world_scan * r->T_target_source);
    impl_->placed.push_back({station, T_world_scan, std::move(pyramid).value()});
    return T_world_scan;
  }
  return std::nullopt;  // not kept as a reference: its pose is only odometry
}

}  // namespace tlsbim::app

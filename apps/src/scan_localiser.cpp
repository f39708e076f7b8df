#include "scan_localiser.hpp"

#include <algorithm>
#include <vector>

#include "tlsbim/common/log.hpp"
#include "tlsbim/registration/icp.hpp"

namespace tlsbim::app {

struct ScanLocaliser::Impl {
  ScanLocaliserConfig config;
  reg::IcpConfig icp;
  struct Placed {
    int station;
    Pose T_world_scan;
    reg::ScanPyramid pyramid;
  };
  std::vector<Placed> placed;
};

ScanLocaliser::ScanLocaliser(ScanLocaliserConfig config) : impl_(std::make_unique<Impl>()) {
  impl_->config = config;
  // Navigation needs centimetres, not the registration's millimetres: stop at the 5 cm level.
  impl_->icp.levels.pop_back();
  impl_->icp.yaw_search_deg = 20.0;  // about 3 sigma of the heading drift over a 6 m leg
  impl_->icp.yaw_search_step_deg = 5.0;
  impl_->icp.gate_m = 1.0;
  impl_->icp.gate_rel = 0.1;
  impl_->icp.threads = config.threads;
  impl_->icp.normals.threads = config.threads;
}

ScanLocaliser::~ScanLocaliser() = default;

std::optional<Pose> ScanLocaliser::place(int station, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior) {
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

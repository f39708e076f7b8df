// A global guess for a pair of levelled scans, for when the prior fails (a robot that lost
// its way, priors that are all identity, a group of stations that meets the rest late):
// FPFH features (Rusu, Blodow & Beetz 2009; PCL's implementation) on a coarse voxel level,
// correspondences by mutual nearest neighbour in feature space, and a 4-DoF RANSAC over pairs
// of correspondences (both scans are levelled, so only yaw and translation are free), each
// hypothesis scored by the correspondences it explains. The best distinct hypotheses come
// back, best first; ICP refines them and the caller verifies them (free space, cycles).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/pose.hpp"

namespace tlsbim::reg {

struct GlobalMatchConfig {
  double feature_radius_m = 0.50;     // FPFH support
  double inlier_m = 0.20;             // a correspondence explained by a hypothesis
  double min_pair_separation_m = 0.8; // the two correspondences of a sample (yaw needs a lever)
  int iterations = 20000;
  std::size_t scoring_subset = 1500;  // correspondences scored per hypothesis (then all for the best)
  std::size_t max_hypotheses = 6;
  double distinct_m = 0.5, distinct_deg = 10.0;  // hypotheses closer than both are one
  std::uint64_t seed = 1;
  int threads = 0;
};

// Per-scan features: its points (levelled frame, a coarse voxel level with normals).
class GlobalFeatures {
 public:
  GlobalFeatures();
  ~GlobalFeatures();
  GlobalFeatures(GlobalFeatures&&) noexcept;
  GlobalFeatures& operator=(GlobalFeatures&&) noexcept;
  std::size_t size() const;
  struct Impl;
  const Impl& impl() const { return *impl_; }
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// Points with a zero normal are left out. An error when too few points have normals.
Result<GlobalFeatures> compute_global_features(const std::vector<Eigen::Vector3f>& points, const std::vector<Eigen::Vector3f>& normals,
                                               const GlobalMatchConfig& config);

struct GlobalHypothesis {
  Pose T_target_source = Pose::Identity();
  std::size_t inliers = 0;  // correspondences within inlier_m
  std::size_t correspondences = 0;
};

std::vector<GlobalHypothesis> global_match(const GlobalFeatures& target, const GlobalFeatures& source, const GlobalMatchConfig& config);

}  // namespace tlsbim::reg

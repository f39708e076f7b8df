// Places each new scan of a session against the scans placed before it: point-to-plane ICP
// (registration/icp.hpp) from the odometry prior, with a yaw search, against the nearest
// placed stations. A station then knows where it stands before it drives on, so odometry
// drift does not compound over the whole session (ScanSessionOptions::localise).
#pragma once

#include <memory>
#include <optional>

#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/pose.hpp"

namespace tlsbim::app {

struct ScanLocaliserConfig {
  double max_distance_m = 12.0;  // reference stations considered, by prior distance
  int references = 2;            // the nearest this many are tried, nearest first
  double min_overlap = 0.15;     // of the new scan's points at the finest level
  int threads = 0;
};

class ScanLocaliser {
 public:
  explicit ScanLocaliser(ScanLocaliserConfig config = {});
  ~ScanLocaliser();
  ScanLocaliser(const ScanLocaliser&) = delete;
  ScanLocaliser& operator=(const ScanLocaliser&) = delete;

  // The scan's pose in the plan frame, or nullopt when it matches no placed scan (the first
  // scan is the reference: it is kept at its prior and nullopt is returned).
  std::optional<Pose> place(int station, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tlsbim::app

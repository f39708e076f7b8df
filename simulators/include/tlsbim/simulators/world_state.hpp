// The simulated world's shared truth: where the robot really is. The robot simulator writes
// it as the base moves; the TLS and RFID simulators read it, so that scans and tag reads are
// taken where the robot really is (not where its odometry believes). Thread-safe.
#pragma once

#include <Eigen/Geometry>
#include <mutex>

namespace tlsbim::sim {

class WorldState {
 public:
  explicit WorldState(const Eigen::Isometry3d& T_world_base = Eigen::Isometry3d::Identity()) : T_world_base_(T_world_base) {}

  Eigen::Isometry3d T_world_base() const {
    std::lock_guard lock(mutex_);
    return T_world_base_;
  }
  void set_T_world_base(const Eigen::Isometry3d& T) {
    std::lock_guard lock(mutex_);
    T_world_base_ = T;
  }

 private:
  mutable std::mutex mutex_;
  Eigen::Isometry3d T_world_base_;
};

}  // namespace tlsbim::sim

// The base and where it stands in the plan frame: a driver opened through StationDevices, its
// odometry frame placed in the world by an anchor (odometry_anchor.hpp), and a keeper thread
// that rewrites the anchor file whenever the wheels moved, so that a killed run resumes from
// where the base stood. Thread-safe; only the session thread connects, drops and places. The
// keeper waits on the base's own updates (wait_for_state): it has nothing to write until the
// wheels turn; it takes part in the session's clock (a ParticipantThread).
#pragma once

#include <atomic>
#include <condition_variable>
#include <chrono>
#include <memory>
#include <mutex>
#include <thread>

#include "tlsbim/acquisition/odometry_anchor.hpp"
#include "tlsbim/acquisition/station_devices.hpp"
#include "tlsbim/common/clock.hpp"

namespace tlsbim::acq {

class BaseTracker {
 public:
  BaseTracker(StationDevices& devices, Clock& clock, const std::filesystem::path& anchor_file)
      : devices_(devices), clock_(clock), anchor_file_(anchor_file) {}
  ~BaseTracker() { stop_keeper(); }
  BaseTracker(const BaseTracker&) = delete;
  BaseTracker& operator=(const BaseTracker&) = delete;

  void start_at(const Pose& T_world_base);  // a new session: the configured start
  bool resume_from_file();                  // the anchor of an interrupted run, if there is one
  // Opens the base, enables it (clearing a watchdog left by a crash) and waits for odometry;
  // the first connection adopts the start, later ones continue from the wheel travel.
  Status connect(std::chrono::milliseconds odometry_timeout);
  void drop();                  // a new link and driver at the next connect()
  dev::MobileBase* base() const;  // null until connected
  Pose T_world_base_now() const;
  Pose T_world_odom() const;
  // The base stands at T_world_base now: odometry continues from there (and the anchor file
  // says so); an error when there is no base or no odometry to anchor to.
  Status place(const Pose& T_world_base);
  void start_keeper();
  void stop_keeper();

 private:
  void keep_anchor_fresh();

  StationDevices& devices_;
  Clock& clock_;
  mutable std::mutex mutex_;
  std::shared_ptr<dev::MobileBase> base_;  // shared with the keeper while it waits on the base
  Pose T_world_odom_ = Pose::Identity();
  OdometryAnchor anchor_;
  bool anchor_has_travel_ = false;  // anchor_.odometer is the base's (not a default)
  AnchorFile anchor_file_;
  ParticipantThread keeper_;
  bool keeper_stop_ = false;  // guarded by mutex_
  std::condition_variable keeper_wake_;
};

}  // namespace tlsbim::acq

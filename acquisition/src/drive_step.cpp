// Driving to a station: the leg under the retry rule, an e-stop as a pause (not a failed
// try), and one recovery from an obstructed leg per station.
#include <cmath>

#include "station_session.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::acq {
namespace {

using std::chrono::milliseconds;
constexpr double kBackOffM = 0.3;  // after an obstructed drive, the base backs off this far before it scans
constexpr double kStillSpeed = 0.002;  // m/s and rad/s: below both, the base is at rest

Pose goal_pose(const Eigen::Vector3d& station, const Pose& T_world_base_now) {
  double yaw = deg_to_rad(station.z());
  if (!std::isfinite(station.z())) {  // heading of arrival
    const Eigen::Vector2d d = station.head<2>() - T_world_base_now.translation().head<2>();
    yaw = d.norm() > 0.05 ? std::atan2(d.y(), d.x()) : yaw_of(T_world_base_now);
  }
  return pose_from_xyz_yaw(station.x(), station.y(), T_world_base_now.translation().z(), yaw);
}

}  // namespace

Status StationSession::drive(int index, int& attempts) {
  bool recovered = false;  // one recovery from an obstruction per station
  for (;;) {
    const Clock::time_point t0 = clock_.now();
    Status s = with_retries(
        config_.retries, clock_,
        [&] {
          ++attempts;
          return drive_once(index);
        },
        [&](int retry, const Error& why) {
          note_retry(label(index) + " drive", retry, why);
          if (why.code == dev::DeviceErrc::disconnected || why.code == dev::DeviceErrc::io) {
            tracker_.drop();  // a new link and driver; the anchor carries the pose across
          }
          // Error bits (e.g. the 0x0200 command watchdog after a stall) are cleared by drive_once.
          return journal(Step::retry, index, 0, "drive: " + why.message);
        });
    summary_.drive_seconds += clock_.seconds_since(t0);
    if (s) return journal(Step::drive_done, index, 0, {}, tracker_.T_world_base_now());
    // The same straight leg from the same believed pose would meet the same obstacle: only
    // once the base has been placed again by a scan is the leg worth driving again.
    if (s.error().code != dev::DeviceErrc::obstructed || recovered) return s;
    recovered = true;
    auto placed = recover_from_obstruction(index);
    const std::string why = placed ? (*placed ? "placed again by a scan" : "its scan matched nothing placed") : placed.error().message;
    spdlog::warn("{} drive: {}; backed off {:.1f} m, {}", label(index), s.error().message, kBackOffM, why);
    if (!placed || !*placed) return s;
    if (Status j = journal(Step::retry, index, 0, "drive: " + s.error().message + "; " + why); !j) return j;
  }
}

Status StationSession::drive_once(int index) {
  if (!tracker_.base()) {
    if (Status s = tracker_.connect(milliseconds(2000)); !s) return s;
  }
  dev::MobileBase& base = *tracker_.base();  // replaced only by this thread
  for (;;) {
    if (dev::is_estop(base.state())) {
      if (Status s = pause_for_estop(index); !s) return s;
    }
    if (base.state().system.error_code != 0) {
      if (Status s = base.clear_errors(); !s) return s;
    }
    const Pose T_odom_goal = tracker_.T_world_odom().inverse() * goal_pose(config_.plan[static_cast<std::size_t>(index)], tracker_.T_world_base_now());
    if (Status s = base.drive_to(T_odom_goal.translation().x(), T_odom_goal.translation().y(), yaw_of(T_odom_goal)); !s) return s;
    Status reached = base.wait_until_reached(config_.timeouts.drive);  // base time: the driver scales it
    if (reached) break;
    (void)base.stop();
    if (!dev::is_estop(base.state())) return reached;
    // An e-stop is a pause, not a failed try: pause, then drive the leg again.
  }
  if (Status s = wait_until_still(base); !s) return s;
  return base.health();
}

// Still: no motion reported for the settle time, so that the scan is not smeared.
Status StationSession::wait_until_still(dev::MobileBase& base) {
  const milliseconds settle = scaled(config_.timeouts.settle);
  std::optional<Clock::time_point> still_since;
  const bool still = base.wait_for_state(
      [&](const dev::RobotBaseState& s) {
        if (std::abs(s.motion.linear_mps) > kStillSpeed || std::abs(s.motion.angular_radps) > kStillSpeed) {
          still_since.reset();
          return false;
        }
        if (!still_since) still_since = clock_.now();
        return clock_.now() - *still_since >= settle;
      },
      settle * 10 + milliseconds(1000));
  if (still) return {};
  return dev::device_error(dev::DeviceErrc::timeout, base.endpoint() + ": " +
                                                         (base.state().frames ? "the base does not come to rest at the station"
                                                                              : "no feedback from the base"));
}

Status StationSession::pause_for_estop(int index) {
  const Clock::time_point t0 = clock_.now();
  const std::string why = label(index) + ": emergency stop engaged";
  spdlog::warn("{}: session paused; release the e-stop to continue (waiting up to {})", why, seconds_text(config_.timeouts.estop_wait));
  if (Status s = journal(Step::paused, index, 0, why); !s) return s;
  dev::MobileBase* base = tracker_.base();
  const bool released = base && base->wait_for_state([](const dev::RobotBaseState& s) { return s.has_system_state && !dev::is_estop(s); },
                                                     config_.timeouts.estop_wait);
  if (released) {
    if (Status s = base->clear_errors(); !s) return s;
    if (Status s = base->enable(); !s) return s;
  }
  const double paused = clock_.seconds_since(t0);
  {
    std::lock_guard lock(summary_mutex_);
    char buf[64];
    std::snprintf(buf, sizeof buf, ", paused %.1f s", paused);
    summary_.pauses.push_back(why + buf + (released ? "" : " (not released)"));
  }
  if (!released) {
    return dev::device_error(dev::DeviceErrc::device_fault, why + " and not released within " + seconds_text(config_.timeouts.estop_wait));
  }
  spdlog::info("{}: e-stop released after {:.1f} s, session continues", label(index), paused);
  return journal(Step::resumed, index);
}

// After an obstructed drive: back off from the obstacle, scan where the base stands and place
// it by that scan (odometry drifts most on long legs: 1 deg/m of heading is 0.45 m sideways
// after 7 m), so that the retried leg starts from where the base really is. The scan is only
// for the placement; nothing is stored. True when the base was placed again.
Result<bool> StationSession::recover_from_obstruction(int index) {
  dev::MobileBase* base = tracker_.base();
  if (!base) return false;
  const Pose T_odom_base = base->state().T_odom_base;
  const Pose T_odom_back = T_odom_base * pose_from_xyz_yaw(-kBackOffM, 0.0, 0.0, 0.0);
  if (Status s = base->drive_to(T_odom_back.translation().x(), T_odom_back.translation().y(), yaw_of(T_odom_base)); !s) return s.error();
  if (Status s = base->wait_until_reached(config_.timeouts.drive); !s) {
    (void)base->stop();
    return s.error();
  }
  auto outcome = scanner_.scan(label(index), progress_.get(), [&] { return label(index) + " scanning to relocalise"; });
  if (!outcome) return std::move(outcome).error();
  auto placed = place_base(index, outcome->cloud, tracker_.T_world_base_now() * *config_.T_base_scanner);
  if (!placed) return placed.error();
  return placed->has_value();
}

}  // namespace tlsbim::acq

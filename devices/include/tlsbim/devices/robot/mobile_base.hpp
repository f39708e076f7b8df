// What the scan session needs of a mobile base (issue 15): drive to a goal in the odometry
// frame, wait for it, stop, clear faults, and its latest state. The AgileX driver over CAN
// (robot_base.hpp) implements it; the session and its tests see only this.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/robot/agilex_codec.hpp"

namespace tlsbim::dev {

// The driver's view of its bus link (RobotBaseState::link).
enum class RobotLink {
  up,            // frames flow; faults, if any, are the base's
  reconnecting,  // the channel failed; reconnect() is retried with back-off
  resyncing,     // the channel is back; waiting for a fresh 0x211 (and re-enabling the base)
  lost,          // the reconnect budget is spent: final for this RobotBase
};

struct RobotBaseState {
  agx::SystemState system;       // latest 0x211
  agx::MotionState motion;       // latest 0x221
  std::array<agx::ActuatorState, agx::kActuatorCount> actuators{};  // latest 0x251..0x258
  Pose T_odom_base = Pose::Identity();
  // The latest 0x311 as sent: cumulative wheel travel, which outlives this driver, so that a
  // new driver (a reconnect, a resumed session) can continue an earlier odometry.
  std::optional<agx::Odometry> odometer;
  bool has_system_state = false;
  bool goal_active = false;
  std::uint64_t frames = 0;      // frames received
  std::uint64_t bad_frames = 0;  // malformed datagrams and frames, ignored
  RobotLink link = RobotLink::up;
  int reconnect_attempts = 0;    // reconnect() calls in the current outage; 0 once up again
  std::uint64_t reconnects = 0;  // successful reconnect() calls since construction
  // Outages after which the base came back out of CAN command mode: it restarted, its 0x311
  // counters with it, so odometry went on from the last pose instead of differencing.
  std::uint64_t odometry_rebases = 0;
};

class MobileBase {
 public:
  virtual ~MobileBase() = default;

  virtual Status enable() = 0;
  virtual Status drive_to(double x, double y, double yaw_rad) = 0;  // goal in the odometry frame
  virtual Status wait_until_reached(std::chrono::milliseconds timeout) = 0;
  virtual Status stop() = 0;          // drops the goal
  virtual Status clear_errors() = 0;  // clears the base's error bits and waits until they are gone
  virtual RobotBaseState state() const = 0;
  virtual Status health() const = 0;  // the fault that stops motion now, if any
  // Waits until `pred` holds for the state (checked on every update), false on timeout.
  virtual bool wait_for_state(const std::function<bool(const RobotBaseState&)>& pred,
                              std::chrono::milliseconds timeout) const = 0;
  virtual std::string endpoint() const = 0;  // the link, for messages ("virtual CAN /tmp/...")
  virtual double track_width() const = 0;    // m, wheel separation (odometry from wheel travel)
};

inline bool is_estop(const RobotBaseState& s) { return s.system.vehicle_state == agx::VehicleState::estop; }

}  // namespace tlsbim::dev

// The AgileX robot base over CAN (protocol V2). enable() switches the base to CAN command
// mode (0x421) and waits until 0x211 confirms it; from then on a tick of the injected Clock
// streams 0x111 at 50 Hz (zero when idle) so that the base's 500 ms watchdog stays quiet; the
// same tick first takes the frames that arrived since the last one. drive_to() sets a
// goal in the odometry frame (the pose at the first 0x311), which a closed-loop controller on
// the odometry integrated from 0x311 reaches under the speed limits; wait_until_reached()
// returns when it is there, or the first fault: stale feedback (no 0x211 for 500 ms), e-stop,
// error bits (0x0200 watchdog), a lost link, or the deadline.
//
// A lost channel (hub restarted, interface down) is not final: the tick calls
// channel.reconnect() with bounded exponential back-off, then re-syncs with the base (0x421
// again if it had been enabled, 0x441 when the outage alone tripped its 0x0200 watchdog) and
// resumes the goal. While that runs every call reports DeviceErrc::disconnected naming the
// bus and the attempt; wait_until_reached() keeps waiting. Only a spent budget is final.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>

#include "tlsbim/common/backoff.hpp"
#include "tlsbim/common/clock.hpp"
#include "tlsbim/common/error.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/can/can_channel.hpp"
#include "tlsbim/devices/robot/agilex_codec.hpp"
#include "tlsbim/devices/robot/mobile_base.hpp"

namespace tlsbim::dev {

struct RobotBaseConfig {
  double max_linear_speed = 0.5;     // m/s
  double max_angular_speed = 0.8;    // rad/s
  double linear_gain = 1.0;          // 1/s: speed per metre of distance left
  double angular_gain = 2.0;         // 1/s: turn rate per radian of heading error
  double position_tolerance = 0.02;  // m
  double yaw_tolerance = 0.02;       // rad
  double track_width = 0.58;         // m, wheel separation (Scout 2.0) for odometry
  std::chrono::milliseconds command_period{20};  // 0x111 stream, 50 Hz
  std::chrono::milliseconds stale_after{500};    // no 0x211 for this long: feedback stale
  std::chrono::milliseconds enable_timeout{1000};
  std::chrono::milliseconds io_timeout{50};      // each send (the tick takes received frames without waiting)
  // Commanded forward at >= 0.05 m/s for stall_after (base time) while odometry shows less than
  // stall_travel: the goal fails as obstructed (something stands in the way; retrying the same
  // straight leg would meet it again).
  std::chrono::milliseconds stall_after{2000};
  double stall_travel = 0.01;  // m
  double time_scale = 1.0;  // > 1: the base's clock runs faster (a simulator's time scale)
  Clock* clock = nullptr;   // every wait, time stamp and the command tick; null: the host's
  // Reconnect after a lost channel: attempt n waits reconnect_backoff.delay(n)
  // (common/backoff.hpp) before it. The driver gives up (RobotLink::lost) when reconnect_timeout has
  // passed since the loss without the base confirming again (once the channel is back the
  // base always gets at least enable_timeout), or after max_reconnect_attempts failed
  // attempts (0: only the timeout bounds them). On `clock`, not scaled by time_scale: a hub
  // or an interface comes back on the host's clock, not the base's.
  Backoff reconnect_backoff{std::chrono::milliseconds(20), std::chrono::milliseconds(1000)};
  std::chrono::milliseconds reconnect_timeout{10000};
  int max_reconnect_attempts = 0;
};

class RobotBase : public MobileBase {
 public:
  explicit RobotBase(CanChannel& channel, RobotBaseConfig config = {});
  ~RobotBase() override;  // stops its tick and sends one zero command
  RobotBase(const RobotBase&) = delete;
  RobotBase& operator=(const RobotBase&) = delete;

  Status enable() override;
  Status drive_to(double x, double y, double yaw_rad) override;  // goal in the odometry frame
  Status wait_until_reached(std::chrono::milliseconds timeout) override;
  Status stop() override;          // drops the goal; the stream goes on with zero
  Status clear_errors() override;  // 0x441, then waits until 0x211 shows no error bits
  RobotBaseState state() const override;
  Status health() const override;  // the fault that stops motion now, if any
  // Waits until `pred` holds for the state (checked on every frame), false on timeout.
  bool wait_for_state(const std::function<bool(const RobotBaseState&)>& pred,
                      std::chrono::milliseconds timeout) const override;
  std::string endpoint() const override;  // the channel's name
  double track_width() const override;
  // Test hook: a paused command thread sends nothing (as if it stalled).
  void pause_command_stream(bool paused);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace tlsbim::dev

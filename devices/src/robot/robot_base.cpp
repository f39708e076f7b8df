#include "tlsbim/devices/robot/robot_base.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <optional>
#include <thread>

#include "tlsbim/common/hex.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev {
namespace {

constexpr int kMaxFramesPerTick = 512;  // a flood on the bus cannot starve the command stream

struct Goal {
  double x = 0.0, y = 0.0, yaw = 0.0;
  bool aligning = false;  // position reached: turning to the final yaw
};

std::string hex16(std::uint16_t v) { return hex(v, 4); }

namespace eb = agx::error_bit;
constexpr std::uint16_t kKnownBits = eb::command_timeout | eb::battery_undervoltage_fault |
                                     eb::battery_undervoltage_warning | eb::rc_signal_lost |
                                     static_cast<std::uint16_t>(eb::motor_comm_1 * 0x0F);  // motors 1..4

std::string attempts_text(int n) { return std::to_string(n) + (n == 1 ? " attempt" : " attempts"); }

std::string describe_errors(std::uint16_t bits) {
  std::string text;
  auto add = [&](std::uint16_t bit, const char* what) {
    if ((bits & bit) == 0) return;
    if (!text.empty()) text += ", ";
    text += what;
  };
  add(agx::error_bit::command_timeout, "command timeout (no 0x111 for 500 ms, base stopped)");
  add(agx::error_bit::battery_undervoltage_fault, "battery under-voltage fault");
  add(agx::error_bit::battery_undervoltage_warning, "battery under-voltage warning");
  add(agx::error_bit::rc_signal_lost, "remote control signal lost");
  for (int n = 1; n <= 4; ++n) {
    const auto bit = static_cast<std::uint16_t>(agx::error_bit::motor_comm_1 << (n - 1));
    const std::string what = "motor driver " + std::to_string(n) + " communication failure";
    add(bit, what.c_str());
  }
  if ((bits & ~kKnownBits) != 0) add(static_cast<std::uint16_t>(bits & ~kKnownBits), "other error bits");
  return text;
}

}  // namespace

struct RobotBase::Impl {
  CanChannel& channel;
  RobotBaseConfig config;
  SteadyClock steady;
  Clock& clock;

  mutable std::mutex mutex;
  mutable std::condition_variable changed;
  RobotBaseState state;
  Clock::time_point last_system_state{};
  std::optional<agx::Odometry> last_odometry;
  std::optional<Goal> goal;
  std::optional<Error> goal_error;  // why the last goal was dropped (obstructed), for wait_until_reached
  std::optional<Clock::time_point> stall_since;  // commanded forward since, with no travel
  Eigen::Vector2d stall_from{0.0, 0.0};
  std::optional<Error> link_error;  // set exactly while state.link != up: what every call reports
  bool enabled = false;
  bool stopping = false;
  std::atomic<bool> paused{false};

  // The current outage (state.link != up).
  std::string loss_cause;              // the channel's error that started it
  std::string last_attempt_error;      // the latest failed reconnect()
  Clock::time_point lost_at{};         // the reconnect budget runs from here
  Clock::time_point reconnected_at{};  // the latest successful reconnect()
  std::uint16_t errors_before_loss = 0;  // 0x211 error bits when the link went
  bool fresh_system_state = false;     // a 0x211 arrived since reconnected_at
  bool base_restarted = false;         // a fresh 0x211 showed the base out of CAN mode
  std::optional<agx::Odometry> held_odometry;  // latest 0x311 while resyncing
  Clock::time_point last_resync_request{};
  Clock::time_point next_attempt_at{};  // while reconnecting: when the next reconnect() is due

  std::unique_ptr<Ticker> ticker;

  Impl(CanChannel& c, RobotBaseConfig cfg) : channel(c), config(cfg), clock(cfg.clock ? *cfg.clock : steady) {}

  Clock::duration scaled(std::chrono::milliseconds d) const {
    const double s = std::max(config.time_scale, 1e-6);
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(
        static_cast<double>(d.count()) / s));
  }
  std::string who() const { return "robot base on " + channel.name(); }
  bool recovering() const { return state.link == RobotLink::reconnecting || state.link == RobotLink::resyncing; }
  std::chrono::milliseconds backoff(int attempt) const { return config.reconnect_backoff.delay(attempt); }
  // When a re-sync gives up: the budget, but never before the base had enable_timeout to answer.
  Clock::time_point resync_deadline() const {
    return std::max(lost_at + config.reconnect_timeout, reconnected_at + scaled(config.enable_timeout));
  }
  // The outage alone explains a 0x0200: the base's watchdog fired because our 0x111 could not
  // reach it. Any other error bit, or a 0x0200 that stood before the loss, is the operator's.
  bool outage_tripped_watchdog() const {
    return state.system.error_code == agx::error_bit::command_timeout &&
           (errors_before_loss & agx::error_bit::command_timeout) == 0;
  }
  bool base_in_can_mode() const {
    return fresh_system_state && state.system.control_mode == agx::ControlMode::can_command;
  }

  void tick();
  void take_frames();
  std::size_t next_frames(std::array<can_frame, 2>& frames);  // under the lock: what this tick sends
  void handle(const can_frame& f);
  void integrate(const agx::Odometry& o);
  agx::MotionCommand control();
  bool stalled(double linear_mps, const Eigen::Vector2d& at, double distance_left);  // under the lock
  std::optional<Error> fault_locked(Clock::time_point now) const;
  void lose_link_locked(const Error& cause);  // the channel failed: start (or go on with) an outage
  void schedule_attempt_locked(Clock::time_point now);
  void attempt_reconnect(std::unique_lock<std::mutex>& lock);  // when the next attempt is due
  void resync_locked();              // on each 0x211 while resyncing
  void give_up_locked(const std::string& detail);
  std::string resync_text() const;
};

void RobotBase::Impl::integrate(const agx::Odometry& o) {
  state.odometer = o;
  if (!last_odometry) {
    last_odometry = o;
    return;
  }
  // Cumulative int32 counters: the difference modulo 2^32 survives a wrap.
  const auto diff = [](std::int32_t now, std::int32_t before) {
    return static_cast<std::int32_t>(static_cast<std::uint32_t>(now) - static_cast<std::uint32_t>(before));
  };
  const double dl = diff(o.left_mm, last_odometry->left_mm) / 1000.0;
  const double dr = diff(o.right_mm, last_odometry->right_mm) / 1000.0;
  last_odometry = o;
  const double ds = 0.5 * (dl + dr);
  const double dyaw = (dr - dl) / config.track_width;
  const double yaw = yaw_of(state.T_odom_base);
  const double mid = yaw + 0.5 * dyaw;
  const Eigen::Vector3d t = state.T_odom_base.translation();
  state.T_odom_base = pose_from_xyz_yaw(t.x() + ds * std::cos(mid), t.y() + ds * std::sin(mid), 0.0,
                                        wrap_angle(yaw + dyaw));
}

void RobotBase::Impl::handle(const can_frame& f) {
  const canid_t id = f.can_id & CAN_SFF_MASK;
  std::lock_guard lock(mutex);
  ++state.frames;
  const bool extended = (f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) != 0;
  if (extended) return;  // not ours
  if (id == agx::kSystemStateId) {
    if (auto m = agx::decode_system_state(f)) {
      state.system = *m;
      state.has_system_state = true;
      last_system_state = clock.now();
      if (state.link == RobotLink::resyncing) resync_locked();
    } else {
      ++state.bad_frames;
    }
  } else if (id == agx::kMotionStateId) {
    if (auto m = agx::decode_motion_state(f)) state.motion = *m; else ++state.bad_frames;
  } else if (id >= agx::kActuatorStateId && id < agx::kActuatorStateId + agx::kActuatorCount) {
    if (auto m = agx::decode_actuator_state(f)) state.actuators[static_cast<std::size_t>(m->motor)] = *m;
    else ++state.bad_frames;
  } else if (id == agx::kOdometryId) {
    if (auto m = agx::decode_odometry(f)) {
      // Until the base confirms after a reconnect we do not know whether its counters went
      // on or restarted; resync_locked() decides what the held frame means.
      if (state.link == RobotLink::up) integrate(*m); else held_odometry = *m;
    } else {
      ++state.bad_frames;
    }
  }
  changed.notify_all();
}

std::string RobotBase::Impl::resync_text() const {
  std::string text = who() + ": bus back after " + attempts_text(state.reconnect_attempts) + ", ";
  if (!fresh_system_state) return text + "waiting for the base's system state (0x211)";
  if (enabled && !base_in_can_mode()) return text + "re-enabling CAN command mode (0x421)";
  return text + "clearing the command timeout (0x0200) the outage caused (0x441)";
}

void RobotBase::Impl::resync_locked() {
  if (!fresh_system_state) {
    fresh_system_state = true;
    // A base that kept power stays in CAN command mode through an outage (its watchdog only
    // stops it). One that answers in another mode restarted, or the remote control took it,
    // and its 0x311 counters may have started again from zero.
    if (enabled && state.system.control_mode != agx::ControlMode::can_command) base_restarted = true;
  }
  if (enabled && (!base_in_can_mode() || outage_tripped_watchdog())) {
    link_error = device_error(DeviceErrc::disconnected, resync_text());  // command_loop sends 0x421 / 0x441
    return;
  }
  if (base_restarted) {
    // Differencing across a restart would read the counters' reset as a drive backwards:
    // go on from the last pose, with the held frame (if any) as the new reference.
    last_odometry = held_odometry;
    if (held_odometry) state.odometer = held_odometry;
    ++state.odometry_rebases;
  } else if (held_odometry) {
    integrate(*held_odometry);  // cumulative counters: one difference spans the whole outage
  }
  held_odometry.reset();
  state.link = RobotLink::up;
  state.reconnect_attempts = 0;
  link_error.reset();
}

void RobotBase::Impl::give_up_locked(const std::string& detail) {
  state.link = RobotLink::lost;
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(clock.now() - lost_at).count();
  link_error = device_error(DeviceErrc::disconnected,
                            who() + ": bus lost, gave up after " + attempts_text(state.reconnect_attempts) +
                                " to reconnect in " + std::to_string(ms) + " ms" + detail + " (cause: " + loss_cause +
                                "); final: create a new RobotBase once the bus is back");
  changed.notify_all();
}

void RobotBase::Impl::lose_link_locked(const Error& cause) {
  const auto now = clock.now();
  if (state.link == RobotLink::up) {
    // A new outage. One lost again while re-syncing goes on with its attempts and budget.
    lost_at = now;
    loss_cause = cause.message;
    last_attempt_error.clear();
    errors_before_loss = state.system.error_code;
    base_restarted = false;
    state.reconnect_attempts = 0;
  }
  state.link = RobotLink::reconnecting;
  schedule_attempt_locked(now);
}

// The next attempt, or the end when the budget is spent. The last wait is cut to the budget,
// so the final attempt falls on its end.
void RobotBase::Impl::schedule_attempt_locked(Clock::time_point now) {
  const auto give_up = lost_at + config.reconnect_timeout;
  if ((config.max_reconnect_attempts > 0 && state.reconnect_attempts >= config.max_reconnect_attempts) || now >= give_up) {
    give_up_locked(last_attempt_error.empty() ? "" : " (last attempt: " + last_attempt_error + ")");
    return;
  }
  const int attempt = state.reconnect_attempts + 1;
  link_error = device_error(DeviceErrc::disconnected,
                            who() + ": bus lost, reconnecting (attempt " + std::to_string(attempt) + "; cause: " + loss_cause +
                                (last_attempt_error.empty() ? "" : "; last attempt: " + last_attempt_error) + ")");
  next_attempt_at = now + std::min<Clock::duration>(backoff(attempt), give_up - now);
  changed.notify_all();
}

void RobotBase::Impl::attempt_reconnect(std::unique_lock<std::mutex>& lock) {
  if (clock.now() < next_attempt_at) return;
  ++state.reconnect_attempts;
  lock.unlock();
  const Status reconnected = channel.reconnect();
  lock.lock();
  if (stopping || state.link != RobotLink::reconnecting) return;
  if (!reconnected) {
    last_attempt_error = reconnected.error().message;
    schedule_attempt_locked(clock.now());
    return;
  }
  ++state.reconnects;
  state.link = RobotLink::resyncing;
  reconnected_at = clock.now();
  fresh_system_state = false;
  held_odometry.reset();
  last_resync_request = {};  // the first request right after the first fresh 0x211
  link_error = device_error(DeviceErrc::disconnected, resync_text());
  changed.notify_all();
}

void RobotBase::Impl::take_frames() {
  for (int n = 0; n < kMaxFramesPerTick; ++n) {
    auto frame = channel.receive(std::chrono::milliseconds(0));
    if (frame) {
      handle(*frame);
      continue;
    }
    const auto code = frame.error().code;
    if (code == DeviceErrc::timeout) return;  // nothing more this tick
    std::lock_guard lock(mutex);
    if (code == DeviceErrc::bad_frame || code == DeviceErrc::device_fault) {
      ++state.bad_frames;  // garbage on the bus or a bus error frame: keep listening
      changed.notify_all();
      continue;
    }
    lose_link_locked(frame.error());  // disconnected, io: the channel itself failed
    return;
  }
}

void RobotBase::Impl::tick() {
  std::unique_lock lock(mutex);
  if (stopping || state.link == RobotLink::lost) return;
  if (state.link == RobotLink::reconnecting) {
    attempt_reconnect(lock);
    if (state.link != RobotLink::resyncing) return;  // no channel to send on yet
  }
  lock.unlock();
  take_frames();
  lock.lock();
  if (state.link == RobotLink::resyncing && clock.now() >= resync_deadline()) {
    const std::string why = !fresh_system_state ? "no 0x211 since the reconnect"
                            : !base_in_can_mode() ? "0x211 does not show CAN command mode (0x01) after 0x421"
                                                  : "0x441 did not clear the command timeout (0x0200)";
    give_up_locked(": the bus came back but the base did not confirm (" + why + ")");
    return;
  }
  if (!enabled || paused.load() || state.link == RobotLink::reconnecting || state.link == RobotLink::lost) return;
  std::array<can_frame, 2> frames{};
  const std::size_t count = next_frames(frames);
  lock.unlock();
  for (std::size_t i = 0; i < count; ++i) {
    (void)channel.send(frames[i], config.io_timeout);  // a lost frame is re-sent next period
  }
}

std::optional<Error> RobotBase::Impl::fault_locked(Clock::time_point now) const {
  if (link_error) return link_error;
  if (!state.has_system_state || now - last_system_state > scaled(config.stale_after)) {
    return device_error(DeviceErrc::timeout, who() + ": stale feedback, no system state (0x211) for " +
                                                 std::to_string(config.stale_after.count()) +
                                                 " ms (is the base powered and on the bus?)");
  }
  if (state.system.vehicle_state == agx::VehicleState::estop) {
    return device_error(DeviceErrc::device_fault, who() + ": emergency stop engaged (0x211 vehicle state 0x01)");
  }
  if (state.system.error_code != 0) {
    return device_error(DeviceErrc::device_fault, who() + ": base reports error " + hex16(state.system.error_code) +
                                                      ": " + describe_errors(state.system.error_code) +
                                                      "; clear_errors() sends 0x441");
  }
  if (state.system.vehicle_state != agx::VehicleState::normal) {
    return device_error(DeviceErrc::device_fault, who() + ": base reports a system exception (0x211 vehicle state 0x02)");
  }
  return std::nullopt;
}

// Watches for a base that is commanded forward and does not move; drops the goal with the
// reason when it has stood for stall_after. True when it did.
bool RobotBase::Impl::stalled(double linear_mps, const Eigen::Vector2d& at, double distance_left) {
  const auto now = clock.now();
  if (std::abs(linear_mps) < 0.05) {
    stall_since.reset();
    return false;
  }
  if (!stall_since || (at - stall_from).norm() > config.stall_travel) {
    stall_since = now;
    stall_from = at;
    return false;
  }
  if (now - *stall_since < scaled(config.stall_after)) return false;
  char text[160];
  std::snprintf(text, sizeof text, "commanded %.2f m/s for %.1f s, the wheels did not turn: obstructed at odometry (%.2f, %.2f), %.2f m short of the goal",
                linear_mps, static_cast<double>(config.stall_after.count()) / 1000.0, at.x(), at.y(), distance_left);
  goal_error = device_error(DeviceErrc::obstructed, who() + ": " + text + " (something stands in the way)");
  goal.reset();
  stall_since.reset();
  state.goal_active = false;
  changed.notify_all();
  return true;
}

agx::MotionCommand RobotBase::Impl::control() {
  if (!goal) return {};
  const double yaw = yaw_of(state.T_odom_base);
  const Eigen::Vector3d t = state.T_odom_base.translation();
  const double dx = goal->x - t.x(), dy = goal->y - t.y();
  const double distance = std::hypot(dx, dy);
  const double tol = config.position_tolerance;
  if (goal->aligning && distance > 2.0 * tol) goal->aligning = false;  // pushed away: drive again
  if (!goal->aligning && distance <= tol) goal->aligning = true;
  agx::MotionCommand cmd;
  if (!goal->aligning) {
    const double heading_error = wrap_angle(std::atan2(dy, dx) - yaw);
    cmd.angular_radps = config.angular_gain * heading_error;
    if (std::abs(heading_error) < 0.35) {  // roughly facing the goal: drive, slower when off
      cmd.linear_mps = std::min(config.linear_gain * distance, config.max_linear_speed) * std::cos(heading_error);
    }
    if (stalled(cmd.linear_mps, t.head<2>(), distance)) return {};
  } else {
    const double yaw_error = wrap_angle(goal->yaw - yaw);
    if (std::abs(yaw_error) <= config.yaw_tolerance) {
      goal.reset();
      state.goal_active = false;
      changed.notify_all();
      return {};
    }
    cmd.angular_radps = config.angular_gain * yaw_error;
  }
  cmd.linear_mps = std::clamp(cmd.linear_mps, -config.max_linear_speed, config.max_linear_speed);
  cmd.angular_radps = std::clamp(cmd.angular_radps, -config.max_angular_speed, config.max_angular_speed);
  return cmd;
}

std::size_t RobotBase::Impl::next_frames(std::array<can_frame, 2>& frames) {
  std::size_t count = 0;
  if (state.link == RobotLink::resyncing) {
    // Re-sync: ask again (every 100 ms, like enable()) for what the outage took, and feed
    // the watchdog with zero until the base confirms; the goal resumes after that. No 0x421
    // before the first fresh 0x211: the mode that one shows tells a restarted base from
    // one that kept power, and an early 0x421 would hide a restart.
    const auto at = clock.now();
    if (fresh_system_state && at - last_resync_request >= scaled(std::chrono::milliseconds(100))) {
      last_resync_request = at;
      if (!base_in_can_mode()) {
        frames[count++] = agx::encode(agx::ControlModeRequest{agx::ControlMode::can_command});
      } else if (outage_tripped_watchdog()) {
        frames[count++] = agx::encode(agx::ErrorClear{0x00});
      }
    }
    frames[count++] = agx::encode(agx::MotionCommand{});
    return count;
  }
  agx::MotionCommand cmd{};
  if (!fault_locked(clock.now())) cmd = control();
  frames[count++] = agx::encode(cmd);
  return count;
}

RobotBase::RobotBase(CanChannel& channel, RobotBaseConfig config)
    : impl_(std::make_unique<Impl>(channel, config)) {
  impl_->ticker = impl_->clock.every(impl_->scaled(impl_->config.command_period), [this] { impl_->tick(); });
}

RobotBase::~RobotBase() {
  bool was_enabled = false;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
    was_enabled = impl_->enabled;
  }
  impl_->changed.notify_all();
  impl_->ticker.reset();
  if (was_enabled) (void)impl_->channel.send(agx::encode(agx::MotionCommand{}), impl_->config.io_timeout);
}

Status RobotBase::enable() {
  Clock& clock = impl_->clock;
  const auto deadline = clock.now() + impl_->scaled(impl_->config.enable_timeout);
  const auto resend = impl_->scaled(std::chrono::milliseconds(100));
  std::optional<Error> send_error;
  for (;;) {
    // A failed send is not final: when the channel is gone the receive thread reconnects,
    // and the base may still confirm before the deadline.
    if (auto s = impl_->channel.send(agx::encode(agx::ControlModeRequest{agx::ControlMode::can_command}),
                                     impl_->config.io_timeout);
        !s && s.error().code != DeviceErrc::timeout) {
      send_error = Error{s.error().code, impl_->who() + ": enable: " + s.error().message};
    }
    std::unique_lock lock(impl_->mutex);
    const auto until = std::min(deadline, clock.now() + resend);
    const bool confirmed = clock.wait_for(lock, impl_->changed, until - clock.now(), [&] {
      return impl_->state.link == RobotLink::lost ||
             (impl_->state.link == RobotLink::up && impl_->state.has_system_state &&
              impl_->state.system.control_mode == agx::ControlMode::can_command);
    });
    if (impl_->state.link == RobotLink::lost) return *impl_->link_error;
    if (confirmed) {
      impl_->enabled = true;
      return {};
    }
    if (clock.now() >= deadline) {
      const std::string within = std::to_string(impl_->config.enable_timeout.count()) + " ms";
      if (impl_->link_error) {
        return Error{impl_->link_error->code, impl_->link_error->message + "; enable: not confirmed within " + within};
      }
      if (send_error) return *send_error;
      return device_error(DeviceErrc::timeout,
                          impl_->who() + ": enable: 0x211 did not confirm CAN command mode within " + within +
                              (impl_->state.has_system_state ? " (base answers, mode stays " +
                                                                   std::to_string(static_cast<int>(impl_->state.system.control_mode)) + ")"
                                                             : " (no 0x211 at all: is the base on the bus?)"));
    }
  }
}

Status RobotBase::drive_to(double x, double y, double yaw_rad) {
  std::lock_guard lock(impl_->mutex);
  if (!impl_->enabled) {
    return device_error(DeviceErrc::protocol, impl_->who() + ": drive_to before enable()");
  }
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(yaw_rad)) {
    return make_error(Errc::invalid_argument, impl_->who() + ": drive_to: goal is not finite");
  }
  if (auto fault = impl_->fault_locked(impl_->clock.now())) return *fault;
  impl_->goal = Goal{x, y, wrap_angle(yaw_rad), false};
  impl_->goal_error.reset();
  impl_->stall_since.reset();
  impl_->state.goal_active = true;
  return {};
}

Status RobotBase::wait_until_reached(std::chrono::milliseconds timeout) {
  Clock& clock = impl_->clock;
  const auto deadline = clock.now() + impl_->scaled(timeout);
  const auto poll = impl_->scaled(std::chrono::milliseconds(20));  // re-check staleness
  std::unique_lock lock(impl_->mutex);
  for (;;) {
    const auto now = clock.now();
    // While the link recovers the goal stands: an outage the budget covers is no failure.
    const bool recovering = impl_->recovering();
    if (!recovering) {
      if (auto fault = impl_->fault_locked(now)) {
        impl_->goal.reset();
        impl_->state.goal_active = false;
        return *fault;
      }
      if (!impl_->goal) {
        if (impl_->goal_error) {
          Error e = *impl_->goal_error;
          impl_->goal_error.reset();
          return e;
        }
        return {};
      }
    }
    if (now >= deadline) {
      const std::string within = "goal not reached within " + std::to_string(timeout.count()) + " ms";
      if (recovering) return Error{impl_->link_error->code, impl_->link_error->message + "; " + within};
      return device_error(DeviceErrc::timeout, impl_->who() + ": " + within);
    }
    const bool had_goal = impl_->goal.has_value();
    const auto link = impl_->state.link;
    clock.wait_for(lock, impl_->changed, std::min(deadline, now + poll) - now,
                   [&] { return impl_->goal.has_value() != had_goal || impl_->state.link != link; });
  }
}

Status RobotBase::stop() {
  std::lock_guard lock(impl_->mutex);
  impl_->goal.reset();
  impl_->state.goal_active = false;
  impl_->changed.notify_all();
  if (impl_->link_error) return *impl_->link_error;
  return {};
}

Status RobotBase::clear_errors() {
  if (auto s = impl_->channel.send(agx::encode(agx::ErrorClear{0x00}), impl_->config.io_timeout); !s) {
    return Error{s.error().code, impl_->who() + ": clear_errors: " + s.error().message};
  }
  const bool cleared = wait_for_state([](const RobotBaseState& s) { return s.system.error_code == 0; },
                                      impl_->config.enable_timeout);
  if (cleared) return {};
  return device_error(DeviceErrc::device_fault, impl_->who() + ": error bits " +
                                                    hex16(state().system.error_code) + " still set after 0x441");
}

RobotBaseState RobotBase::state() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->state;
}

Status RobotBase::health() const {
  std::lock_guard lock(impl_->mutex);
  if (auto fault = impl_->fault_locked(impl_->clock.now())) return *fault;
  return {};
}

bool RobotBase::wait_for_state(const std::function<bool(const RobotBaseState&)>& pred,
                               std::chrono::milliseconds timeout) const {
  std::unique_lock lock(impl_->mutex);
  return impl_->clock.wait_for(lock, impl_->changed, timeout, [&] { return pred(impl_->state); });
}

void RobotBase::pause_command_stream(bool paused) { impl_->paused.store(paused); }

std::string RobotBase::endpoint() const { return impl_->channel.name(); }

double RobotBase::track_width() const { return impl_->config.track_width; }

}  // namespace tlsbim::dev

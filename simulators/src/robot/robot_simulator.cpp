#include "tlsbim/simulators/robot/robot_simulator.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numbers>
#include <vector>

#include "tlsbim/common/random.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::sim {
namespace {

namespace agx = dev::agx;
constexpr int kMaxFramesPerStep = 256;  // a flood on the bus cannot stall the physics

double approach(double value, double target, double max_step) {
  return value + std::clamp(target - value, -max_step, max_step);
}

int every_n_steps(double update_hz, double rate_hz) {
  return std::max(1, static_cast<int>(std::lround(update_hz / std::max(rate_hz, 1e-3))));
}

}  // namespace

struct RobotSimulator::Impl {
  dev::CanChannel& channel;
  WorldState& world;
  RobotSimulatorConfig config;
  SteadyClock steady;
  Clock& clock;

  mutable std::mutex mutex;

  // Guarded by mutex.
  agx::SystemState system;
  agx::MotionCommand command;
  double last_command_s = 0.0;
  double sim_time_s = 0.0;
  bool publishing = true;
  double v = 0.0, w = 0.0;                 // actual body speeds (wheel frame)
  double wheel_left_m = 0.0, wheel_right_m = 0.0;  // cumulative wheel travel
  double x = 0.0, y = 0.0, yaw = 0.0;      // true pose
  RobotSimulatorStats stats;

  // Tick only.
  Rng rng;
  // Odometry error of the current leg (motion between two stops), drawn when the base starts
  // moving: the scene's drift is per leg (σ = distance_pct % of the leg, σ = yaw_deg_per_m ×
  // leg length), so that it compounds along the path as in docs/session-format.md.
  double scale_bias = 0.0;  // translation error (fraction)
  double yaw_bias = 0.0;    // heading error, rad per metre
  double turn_bias = 0.0;   // turning error (fraction of the angle turned), σ = wheel_slip
  bool standing = true;
  bool in_contact = false;  // the last step was stopped by an obstacle
  void draw_leg_errors() {
    scale_bias = rng.normal() * config.model.odometry_drift.distance_pct / 100.0;
    yaw_bias = rng.normal() * deg_to_rad(config.model.odometry_drift.yaw_deg_per_m);
    turn_bias = rng.normal() * config.wheel_slip;
  }
  std::uint8_t count = 0;
  std::int64_t step = 0;

  // Tick only: the bus outage being recovered from.
  int reconnect_attempt = 0;
  Clock::time_point next_reconnect{};

  std::unique_ptr<Ticker> ticker;

  Impl(dev::CanChannel& c, WorldState& wo, const RobotSimulatorConfig& cfg)
      : channel(c), world(wo), config(cfg), clock(cfg.clock ? *cfg.clock : steady), rng(derive_seed(cfg.seed, 0x5C0u)) {
    x = cfg.model.start.x();
    y = cfg.model.start.y();
    yaw = wrap_angle(deg_to_rad(cfg.model.start.z()));
    system.battery_v = cfg.battery_full_v;
    system.control_mode = agx::ControlMode::standby;
    draw_leg_errors();
    world.set_T_world_base(pose_from_xyz_yaw(x, y, 0.0, yaw));
  }

  void tick();
  void take_frames();
  void reconnect();
  void handle(const can_frame& f);
  std::vector<can_frame> advance(double dt);  // under the lock; frames to publish
  bool blocked(double nx, double ny);          // under the lock
};

void RobotSimulator::Impl::handle(const can_frame& f) {
  std::lock_guard lock(mutex);
  const canid_t id = f.can_id & CAN_SFF_MASK;
  if ((f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0) return;
  if (id == agx::kMotionCommandId) {
    auto m = agx::decode_motion_command(f);
    if (!m) {
      ++stats.bad_frames;
      return;
    }
    if (system.control_mode != agx::ControlMode::can_command) return;  // ignored outside CAN mode
    last_command_s = sim_time_s;
    if ((system.error_code & agx::error_bit::command_timeout) == 0) command = *m;
    ++stats.commands;
  } else if (id == agx::kControlModeId) {
    auto m = agx::decode_control_mode(f);
    if (!m) {
      ++stats.bad_frames;
      return;
    }
    if (m->mode == agx::ControlMode::can_command && system.control_mode != agx::ControlMode::can_command) {
      last_command_s = sim_time_s;  // the watchdog starts now
    }
    system.control_mode = m->mode;
  } else if (id == agx::kErrorClearId) {
    auto m = agx::decode_error_clear(f);
    if (!m) {
      ++stats.bad_frames;
      return;
    }
    if (m->code == 0x00) {
      system.error_code = 0;
      last_command_s = sim_time_s;
    }
  }
}

void RobotSimulator::Impl::take_frames() {
  for (int n = 0; n < kMaxFramesPerStep; ++n) {
    auto f = channel.receive(std::chrono::milliseconds(0));
    if (f) {
      handle(*f);
      reconnect_attempt = 0;
    } else if (f.error().code == dev::DeviceErrc::bad_frame) {
      std::lock_guard lock(mutex);
      ++stats.bad_frames;
    } else {
      if (f.error().code != dev::DeviceErrc::timeout) reconnect();  // the bus is gone: get back on it
      return;
    }
  }
}

void RobotSimulator::Impl::reconnect() {
  const auto now = clock.now();
  if (now < next_reconnect) return;
  ++reconnect_attempt;
  if (channel.reconnect()) {
    std::lock_guard lock(mutex);
    ++stats.reconnects;
    reconnect_attempt = 0;
    return;
  }
  next_reconnect = now + config.reconnect_backoff.delay(reconnect_attempt);
}

constexpr double kContactRelease = 0.01;  // m off an obstacle before a touch counts as a new contact

// True when moving the centre to (nx, ny) would bring the collision disc into an obstacle (or
// deeper into one it already touches); counts each new contact.
bool RobotSimulator::Impl::blocked(double nx, double ny) {
  if (!config.obstacles || (nx == x && ny == y)) return false;
  const Clearance next = nearest_obstacle(*config.obstacles, {nx, ny});
  const bool stop = next.distance < config.collision_radius && next.distance < nearest_obstacle(*config.obstacles, {x, y}).distance;
  if (stop && !in_contact) {
    ++stats.collisions;
    stats.last_contact = next.what;
    spdlog::warn("simulated base: ran into {} at ({:.2f}, {:.2f}), yaw {:.0f} deg", next.what, x, y, rad_to_deg(yaw));
    in_contact = true;
  }
  if (!stop && next.distance > config.collision_radius + kContactRelease) in_contact = false;  // sliding along is one contact
  return stop;
}

std::vector<can_frame> RobotSimulator::Impl::advance(double dt) {
  sim_time_s += dt;
  const bool can_mode = system.control_mode == agx::ControlMode::can_command;
  if (can_mode && (system.error_code & agx::error_bit::command_timeout) == 0 &&
      sim_time_s - last_command_s > static_cast<double>(config.watchdog.count()) / 1000.0) {
    system.error_code = static_cast<std::uint16_t>(system.error_code | agx::error_bit::command_timeout);
    command = {};
  }
  const bool estop = system.vehicle_state == agx::VehicleState::estop;
  const bool may_move = can_mode && !estop && system.error_code == 0;
  const double v_target = may_move ? std::clamp(command.linear_mps, -config.model.max_speed, config.model.max_speed) : 0.0;
  const double w_target = may_move ? std::clamp(command.angular_radps, -config.max_angular_speed, config.max_angular_speed) : 0.0;
  if (estop) {
    v = 0.0;
    w = 0.0;
  } else {
    v = approach(v, v_target, config.max_linear_accel * dt);
    w = approach(w, w_target, config.max_angular_accel * dt);
  }
  const bool still = v == 0.0 && w == 0.0;
  if (standing && !still) draw_leg_errors();  // a new leg
  standing = still;
  // Wheels turn by the commanded body motion; the ground follows less (slip) and with drift.
  const double half = 0.5 * config.track_width;
  const double dl = (v - w * half) * dt, dr = (v + w * half) * dt;
  wheel_left_m += dl;
  wheel_right_m += dr;
  double ds_wheel = 0.5 * (dl + dr);
  const double dyaw_wheel = (dr - dl) / config.track_width;
  const double step_noise = 0.25 * config.model.odometry_drift.distance_pct / 100.0;
  // Drawn only while the wheels turn: standing still (however long) leaves the sequence as
  // it is, so the same seed drives the same legs whatever the waits between them.
  double ds = ds_wheel == 0.0 ? 0.0 : ds_wheel * (1.0 - config.wheel_slip + scale_bias + step_noise * rng.normal());
  const double dyaw = dyaw_wheel * (1.0 + turn_bias) + std::abs(ds_wheel) * yaw_bias;
  const double mid = yaw + 0.5 * dyaw;
  if (blocked(x + ds * std::cos(mid), y + ds * std::sin(mid))) {
    // Against the obstacle the body stops and the wheels stall: only the turn on the spot
    // remains, so odometry shows no travel either (what the driver's stall check sees).
    wheel_left_m -= 0.5 * (dl + dr);
    wheel_right_m -= 0.5 * (dl + dr);
    ds = ds_wheel = 0.0;
    v = 0.0;
  }
  x += ds * std::cos(mid);
  y += ds * std::sin(mid);
  yaw = wrap_angle(yaw + dyaw);
  world.set_T_world_base(pose_from_xyz_yaw(x, y, 0.0, yaw));
  const double drain = config.battery_drain_v_per_hour * dt / 3600.0 + config.battery_drain_v_per_km * std::abs(ds_wheel) / 1000.0;
  system.battery_v = std::max(0.0, system.battery_v - drain);
  if (system.battery_v < 22.0) system.error_code = static_cast<std::uint16_t>(system.error_code | agx::error_bit::battery_undervoltage_fault);
  else if (system.battery_v < 22.5) system.error_code = static_cast<std::uint16_t>(system.error_code | agx::error_bit::battery_undervoltage_warning);

  ++step;
  std::vector<can_frame> out;
  if (!publishing) return out;
  if (step % every_n_steps(config.update_hz, config.state_hz) == 0) {
    system.count = count++;
    out.push_back(agx::encode(system));
    out.push_back(agx::encode(agx::MotionState{v, w}));
  }
  if (step % every_n_steps(config.update_hz, config.odometry_hz) == 0) {
    out.push_back(agx::encode(agx::Odometry{static_cast<std::int32_t>(std::lround(wheel_left_m * 1000.0)),
                                            static_cast<std::int32_t>(std::lround(wheel_right_m * 1000.0))}));
    // Scout motor order: 1 front right, 2 front left, 3 rear left, 4 rear right.
    const double speeds[2] = {v + w * half, v - w * half};      // right, left [m/s]
    const double travel[2] = {wheel_right_m, wheel_left_m};
    for (int motor = 0; motor < 4; ++motor) {
      const int side = (motor == 1 || motor == 2) ? 1 : 0;
      const double wheel_rpm = speeds[side] / (2.0 * std::numbers::pi * config.wheel_radius) * 60.0;
      const double turns = travel[side] / (2.0 * std::numbers::pi * config.wheel_radius);
      agx::ActuatorState a;
      a.motor = motor;
      a.rpm = static_cast<std::int16_t>(std::clamp(std::lround(wheel_rpm * config.gear_ratio), -32768L, 32767L));
      a.current_a = 0.8 + 4.0 * std::abs(speeds[side]);
      a.pulse_count = static_cast<std::int32_t>(static_cast<std::int64_t>(std::llround(turns * config.pulses_per_wheel_turn)) & 0xFFFFFFFF);
      out.push_back(agx::encode(a));
    }
  }
  stats.published += out.size();
  stats.sim_time_s = sim_time_s;
  return out;
}

void RobotSimulator::Impl::tick() {
  take_frames();
  std::vector<can_frame> frames;
  {
    std::lock_guard lock(mutex);
    frames = advance(1.0 / config.update_hz);
  }
  for (const auto& f : frames) (void)channel.send(f, std::chrono::milliseconds(10));
}

RobotSimulator::RobotSimulator(dev::CanChannel& channel, WorldState& world, RobotSimulatorConfig config)
    : impl_(std::make_unique<Impl>(channel, world, config)) {
  const double period_s = 1.0 / (impl_->config.update_hz * std::max(impl_->config.time_scale, 1e-6));
  impl_->ticker = impl_->clock.every(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period_s)),
                                     [this] { impl_->tick(); });
}

RobotSimulator::~RobotSimulator() { impl_->ticker.reset(); }

void RobotSimulator::set_estop(bool engaged) {
  std::lock_guard lock(impl_->mutex);
  impl_->system.vehicle_state = engaged ? agx::VehicleState::estop : agx::VehicleState::normal;
}

void RobotSimulator::set_obstacles(std::shared_ptr<const FloorObstacles> obstacles) {
  std::lock_guard lock(impl_->mutex);
  impl_->config.obstacles = std::move(obstacles);
  impl_->in_contact = false;
}

void RobotSimulator::set_publishing(bool on) {
  std::lock_guard lock(impl_->mutex);
  impl_->publishing = on;
}

void RobotSimulator::set_battery(double volts) {
  std::lock_guard lock(impl_->mutex);
  impl_->system.battery_v = volts;
}

Pose RobotSimulator::T_world_base() const {
  std::lock_guard lock(impl_->mutex);
  return pose_from_xyz_yaw(impl_->x, impl_->y, 0.0, impl_->yaw);
}

agx::SystemState RobotSimulator::system_state() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->system;
}

RobotSimulatorStats RobotSimulator::stats() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

}  // namespace tlsbim::sim

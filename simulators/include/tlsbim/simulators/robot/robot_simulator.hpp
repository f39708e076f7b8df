// The AgileX base as a real peer on a CAN channel (usually a VirtualCanChannel node): it
// answers protocol V2 exactly as docs/devices/robot-can.md describes. Differential-drive
// kinematics integrated at a fixed step, one tick of the injected Clock (sim time; on the
// steady clock time_scale > 1 runs it faster than the wall), wheel slip and odometry drift (RobotModel::odometry_drift,
// seeded), acceleration limits, battery drain, the 500 ms command watchdog (stops the base,
// sets error bit 0x0200 until 0x441), e-stop injection. The true pose goes to WorldState.
// Each step first takes the frames that arrived since the last one (a base's controller reads
// its CAN mailbox once per control cycle), then integrates and publishes. When the bus goes
// away (hub restarted) the base keeps moving and stepping, and calls channel.reconnect() with
// back-off until it is on the bus again: the wheel counters, pose and error bits go on as a
// powered base's would.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "tlsbim/common/backoff.hpp"
#include "tlsbim/common/clock.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/can/can_channel.hpp"
#include "tlsbim/devices/robot/agilex_codec.hpp"
#include "tlsbim/scene/floor_obstacles.hpp"
#include "tlsbim/scene/scene.hpp"
#include "tlsbim/simulators/world_state.hpp"

namespace tlsbim::sim {

struct RobotSimulatorConfig {
  RobotModel model;                   // start pose (x, y, yaw_deg), drift, max speed
  double max_angular_speed = 1.5;     // rad/s
  double max_linear_accel = 1.0;      // m/s^2
  double max_angular_accel = 3.0;     // rad/s^2
  double track_width = 0.58;          // m
  double wheel_radius = 0.165;        // m
  double gear_ratio = 40.0;           // motor turns per wheel turn (rpm in 0x251..)
  double pulses_per_wheel_turn = 4096.0;
  double wheel_slip = 0.01;           // fraction of wheel travel the ground does not follow
  double update_hz = 100.0;           // kinematics step (sim time)
  double state_hz = 50.0;             // 0x211, 0x221
  double odometry_hz = 50.0;          // 0x311, 0x251..0x254
  std::chrono::milliseconds watchdog{500};  // sim time without 0x111 in CAN mode
  double battery_full_v = 26.4;
  double battery_drain_v_per_hour = 0.6;  // idle
  double battery_drain_v_per_km = 1.0;    // extra, driving
  double time_scale = 1.0;            // sim seconds per second of `clock`
  Clock* clock = nullptr;             // what steps the base; null: the host's steady clock
  std::uint64_t seed = 1;
  // Back on the bus after the channel failed: reconnect() after reconnect_backoff.delay(n) of
  // `clock` (not scaled), until it works or the simulator stops.
  Backoff reconnect_backoff{std::chrono::milliseconds(20), std::chrono::milliseconds(200)};
  // What the base cannot drive through (floor_obstacles.hpp); none: an open floor. A step that
  // would bring the base's collision disc into one is not taken: the body stops (speed 0, the
  // wheels stall, so odometry stands too) while turning on the spot stays possible.
  std::shared_ptr<const FloorObstacles> obstacles;
  double collision_radius = kBaseCollisionRadius;  // m
};

struct RobotSimulatorStats {
  std::uint64_t commands = 0;     // 0x111 accepted
  std::uint64_t bad_frames = 0;   // garbage received
  std::uint64_t published = 0;    // frames sent
  std::uint64_t reconnects = 0;   // times back on the bus after the channel failed
  std::uint64_t collisions = 0;   // moves stopped by an obstacle (one per contact, not per step)
  std::string last_contact;       // what the base last ran into
  double sim_time_s = 0.0;
};

class RobotSimulator {
 public:
  // Starts stepping; the true pose is written to `world` on every step.
  RobotSimulator(dev::CanChannel& channel, WorldState& world, RobotSimulatorConfig config = {});
  ~RobotSimulator();
  RobotSimulator(const RobotSimulator&) = delete;
  RobotSimulator& operator=(const RobotSimulator&) = delete;

  void set_estop(bool engaged);
  void set_publishing(bool on);  // off: the base goes silent (tests of stale feedback)
  // What the base collides with from now on (a person stepping into its path, and away).
  void set_obstacles(std::shared_ptr<const FloorObstacles> obstacles);
  void set_battery(double volts);
  Pose T_world_base() const;     // the true pose
  dev::agx::SystemState system_state() const;  // what the next 0x211 will say
  RobotSimulatorStats stats() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace tlsbim::sim

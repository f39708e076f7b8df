// RobotBase (driver) against RobotSimulator (the base) over the virtual CAN hub, one process.
// Both run on a clock 2x faster than the wall (time_scale), so each test takes seconds.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <future>
#include <thread>

#include "can_test_util.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/devices/can/virtual_can_channel.hpp"
#include "tlsbim/devices/can/virtual_can_hub.hpp"
#include "tlsbim/devices/robot/robot_base.hpp"
#include "tlsbim/simulators/robot/robot_simulator.hpp"

using namespace std::chrono_literals;
using namespace tlsbim;
using namespace tlsbim::dev;

namespace {

constexpr double kTimeScale = 2.0;

class RobotOverCan : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = test::unique_socket_path("robot");
    restart_hub();
    ASSERT_TRUE(hub_);
    for (auto* node : {&driver_node_, &sim_node_, &other_node_}) {
      auto n = VirtualCanChannel::connect(path_);
      ASSERT_TRUE(n.ok()) << n.error().message;
      *node = std::move(n.value());
    }
    ASSERT_TRUE(hub_->wait_for_nodes(3, 2s));

    sim_config_.model.start = Eigen::Vector3d(1.0, 2.0, 30.0);
    sim_config_.model.odometry_drift = {2.0, 1.0};
    sim_config_.wheel_slip = 0.02;
    sim_config_.time_scale = kTimeScale;
    sim_config_.seed = 11;
    world_ = std::make_unique<sim::WorldState>();
    sim_ = std::make_unique<sim::RobotSimulator>(*sim_node_, *world_, sim_config_);
    T_world_odom_ = pose_from_xyz_yaw(1.0, 2.0, 0.0, deg_to_rad(30.0));

    base_ = std::make_unique<RobotBase>(*driver_node_, base_config());
  }
  void TearDown() override {
    base_.reset();
    sim_.reset();
  }

  static RobotBaseConfig base_config() {
    RobotBaseConfig config;
    config.time_scale = kTimeScale;
    return config;
  }
  void rebuild_base(const RobotBaseConfig& config) {
    base_.reset();
    base_ = std::make_unique<RobotBase>(*driver_node_, config);
  }
  // A hub at path_, again: `tlsbim sim` restarted, as far as the nodes can tell.
  void restart_hub() {
    VirtualCanHubConfig config;
    config.path = path_;
    auto hub = VirtualCanHub::start(config);
    ASSERT_TRUE(hub.ok()) << hub.error().message;
    hub_ = std::move(hub.value());
  }
  // For conditions nothing notifies about (the simulator's state): polled until `timeout`.
  template <class Pred>
  static bool eventually(Pred pred, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!pred()) {
      if (std::chrono::steady_clock::now() >= deadline) return false;
      std::this_thread::sleep_for(2ms);
    }
    return true;
  }
  // Starts a drive and returns once the base is moving and `travelled_m` from the start.
  void drive_and_wait_until_moving(double x, double y, double yaw_deg, double travelled_m = 0.0) {
    ASSERT_TRUE(base_->enable().ok());
    ASSERT_TRUE(drive_to_world(x, y, yaw_deg).ok());
    ASSERT_TRUE(base_->wait_for_state(
        [&](const RobotBaseState& s) {
          return s.motion.linear_mps > 0.2 && s.T_odom_base.translation().norm() >= travelled_m;
        },
        10s));
  }

  // The truth is off the odometry by slip (2 %) and drift (2 %/m, 1 deg/m): about 5 cm after
  // the 1-1.2 m drives here (seed 11), against the controller's 2 cm on odometry.
  // The goal given in world coordinates, in the odometry frame (the start pose).
  Status drive_to_world(double x, double y, double yaw_deg) {
    const Pose T_odom_goal = T_world_odom_.inverse() * pose_from_xyz_yaw(x, y, 0.0, deg_to_rad(yaw_deg));
    return base_->drive_to(T_odom_goal.translation().x(), T_odom_goal.translation().y(), yaw_of(T_odom_goal));
  }
  void expect_true_pose_near(double x, double y, double yaw_deg, double tol_m, double tol_deg) {
    const Pose T = world_->T_world_base();
    EXPECT_LT(std::hypot(T.translation().x() - x, T.translation().y() - y), tol_m);
    EXPECT_LT(std::abs(rad_to_deg(wrap_angle(yaw_of(T) - deg_to_rad(yaw_deg)))), tol_deg);
  }

  std::string path_;
  sim::RobotSimulatorConfig sim_config_;
  std::unique_ptr<VirtualCanHub> hub_;
  std::unique_ptr<VirtualCanChannel> driver_node_, sim_node_, other_node_;
  std::unique_ptr<sim::WorldState> world_;
  std::unique_ptr<sim::RobotSimulator> sim_;
  std::unique_ptr<RobotBase> base_;
  Pose T_world_odom_;
};

}  // namespace

TEST_F(RobotOverCan, EnableDriveToGoalAndStop) {
  ASSERT_TRUE(base_->enable().ok());
  EXPECT_EQ(base_->state().system.control_mode, agx::ControlMode::can_command);
  ASSERT_TRUE(drive_to_world(2.0, 2.6, 90.0).ok());
  auto reached = base_->wait_until_reached(30s);
  ASSERT_TRUE(reached.ok()) << reached.error().message;
  // Odometry says the goal within the controller's tolerance; the truth differs by slip/drift.
  const RobotBaseState s = base_->state();
  const Pose T_world_believed = T_world_odom_ * s.T_odom_base;
  EXPECT_NEAR(T_world_believed.translation().x(), 2.0, 0.03);
  EXPECT_NEAR(T_world_believed.translation().y(), 2.6, 0.03);
  expect_true_pose_near(2.0, 2.6, 90.0, 0.08, 4.0);
  EXPECT_TRUE(base_->stop().ok());
  EXPECT_TRUE(base_->wait_for_state(
      [](const RobotBaseState& st) { return st.motion.linear_mps == 0.0 && st.motion.angular_radps == 0.0; }, 2s));
  EXPECT_TRUE(base_->health().ok());
  EXPECT_GT(s.actuators[0].pulse_count, 0);  // the wheels turned forward
  EXPECT_GT(s.system.battery_v, 20.0);
}

TEST_F(RobotOverCan, WatchdogFiresWhenTheCommandThreadStalls) {
  ASSERT_TRUE(base_->enable().ok());
  base_->pause_command_stream(true);
  ASSERT_TRUE(base_->wait_for_state(
      [](const RobotBaseState& s) { return (s.system.error_code & agx::error_bit::command_timeout) != 0; }, 5s));
  auto health = base_->health();
  ASSERT_FALSE(health.ok());
  EXPECT_EQ(health.error().code, DeviceErrc::device_fault);
  EXPECT_NE(health.error().message.find("0x0200"), std::string::npos) << health.error().message;
  EXPECT_NE(health.error().message.find("command timeout"), std::string::npos);
  EXPECT_FALSE(drive_to_world(1.5, 2.0, 30.0).ok());
  base_->pause_command_stream(false);
  auto cleared = base_->clear_errors();
  ASSERT_TRUE(cleared.ok()) << cleared.error().message;
  EXPECT_TRUE(base_->health().ok());
  ASSERT_TRUE(drive_to_world(1.3, 2.0, 30.0).ok());
  EXPECT_TRUE(base_->wait_until_reached(30s).ok());
}

TEST_F(RobotOverCan, DroppedAndDelayedFramesStillConverge) {
  CanFaults faults;
  faults.drop_probability = 0.15;
  faults.delay = 3ms;
  faults.delay_jitter = 4ms;
  faults.seed = 5;
  hub_->set_faults(faults);
  ASSERT_TRUE(base_->enable().ok());
  ASSERT_TRUE(drive_to_world(1.8, 1.4, -45.0).ok());
  auto reached = base_->wait_until_reached(40s);
  ASSERT_TRUE(reached.ok()) << reached.error().message;
  expect_true_pose_near(1.8, 1.4, -45.0, 0.1, 5.0);
  EXPECT_GT(hub_->stats().dropped, 0u);
}

TEST_F(RobotOverCan, StaleFeedbackWhenTheBaseGoesSilent) {
  ASSERT_TRUE(base_->enable().ok());
  ASSERT_TRUE(drive_to_world(5.0, 2.0, 0.0).ok());
  sim_->set_publishing(false);
  auto reached = base_->wait_until_reached(30s);
  ASSERT_FALSE(reached.ok());
  EXPECT_EQ(reached.error().code, DeviceErrc::timeout);
  EXPECT_NE(reached.error().message.find("stale feedback"), std::string::npos) << reached.error().message;
  EXPECT_NE(reached.error().message.find("0x211"), std::string::npos);
  EXPECT_FALSE(base_->health().ok());
  EXPECT_FALSE(base_->state().goal_active);
}

TEST_F(RobotOverCan, EstopStopsTheBaseAndIsReported) {
  ASSERT_TRUE(base_->enable().ok());
  ASSERT_TRUE(drive_to_world(4.0, 2.0, 30.0).ok());
  ASSERT_TRUE(base_->wait_for_state([](const RobotBaseState& s) { return s.motion.linear_mps > 0.05; }, 5s));
  sim_->set_estop(true);
  auto reached = base_->wait_until_reached(30s);
  ASSERT_FALSE(reached.ok());
  EXPECT_EQ(reached.error().code, DeviceErrc::device_fault);
  EXPECT_NE(reached.error().message.find("emergency stop"), std::string::npos) << reached.error().message;
  EXPECT_TRUE(base_->wait_for_state([](const RobotBaseState& s) { return s.motion.linear_mps == 0.0; }, 2s));
  sim_->set_estop(false);
  EXPECT_TRUE(base_->wait_for_state(
      [](const RobotBaseState& s) { return s.system.vehicle_state == agx::VehicleState::normal; }, 2s));
  EXPECT_TRUE(base_->health().ok());
}

TEST_F(RobotOverCan, BatteryDrainsAndUnderVoltageIsReported) {
  const double full = sim_->system_state().battery_v;
  ASSERT_TRUE(base_->enable().ok());
  ASSERT_TRUE(base_->wait_for_state([](const RobotBaseState& s) { return s.system.battery_v > 25.0; }, 2s));
  EXPECT_LT(sim_->system_state().battery_v, full);
  sim_->set_battery(21.8);
  ASSERT_TRUE(base_->wait_for_state(
      [](const RobotBaseState& s) { return (s.system.error_code & agx::error_bit::battery_undervoltage_fault) != 0; },
      2s));
  auto health = base_->health();
  ASSERT_FALSE(health.ok());
  EXPECT_NE(health.error().message.find("under-voltage"), std::string::npos) << health.error().message;
}

TEST_F(RobotOverCan, GarbageOnTheBusDoesNotCrashTheDriver) {
  Rng rng(99);
  int malformed = 0;
  for (int i = 0; i < 600; ++i) {
    unsigned char bytes[40];
    for (auto& b : bytes) b = static_cast<unsigned char>(rng.next());
    can_frame f{};
    std::memcpy(&f, bytes, sizeof(f));
    std::size_t size = sizeof(f);
    switch (i % 4) {
      case 0:  // a datagram that is not one can_frame
        size = 1 + rng.next() % 39;
        if (size == sizeof(f)) size = 17;
        ++malformed;
        break;
      case 1:  // a can_frame with an impossible length
        f.len = static_cast<__u8>(9 + rng.next() % 200);
        ++malformed;
        break;
      case 2:  // one of the base's ids with a short payload
        f.can_id = static_cast<canid_t>(std::array<int, 4>{0x211, 0x221, 0x311, 0x252}[rng.next() % 4]);
        f.len = static_cast<__u8>(rng.next() % 8);
        ++malformed;
        break;
      default:  // a well-formed frame nobody here uses
        f.can_id = static_cast<canid_t>(0x600 + rng.next() % 0x1FF);
        f.len = 8;
        break;
    }
    // Sent from `bytes` (40 long), so a datagram longer than one can_frame reads no further than the buffer.
    std::memcpy(bytes, &f, sizeof(f));
    ASSERT_TRUE(other_node_->send_raw(bytes, size, 200ms).ok());
    if (i % 40 == 39) {  // pace the flood: a node's socket holds ~200 datagrams, the hub drops beyond
      ASSERT_TRUE(base_->wait_for_state(
          [&](const RobotBaseState& s) { return s.bad_frames >= static_cast<std::uint64_t>(malformed); }, 5s));
    }
  }
  ASSERT_TRUE(base_->wait_for_state(
      [&](const RobotBaseState& s) { return s.bad_frames >= static_cast<std::uint64_t>(malformed); }, 10s))
      << base_->state().bad_frames << " of " << malformed;
  ASSERT_TRUE(base_->enable().ok());
  ASSERT_TRUE(drive_to_world(1.5, 2.2, 30.0).ok());
  auto reached = base_->wait_until_reached(30s);
  EXPECT_TRUE(reached.ok()) << reached.error().message;
  EXPECT_GT(sim_->stats().bad_frames, 0u);
}

// The bus goes away mid-drive for longer than the base's 500 ms watchdog (which stops it and
// latches 0x0200) and comes back at the same path: the driver reconnects with back-off, clears
// the watchdog error, resumes the goal, and its odometry spans the outage.
TEST_F(RobotOverCan, BusLostMidDriveReconnectsAndReachesTheGoal) {
  drive_and_wait_until_moving(2.3, 2.75, 30.0);  // 1.5 m straight ahead
  auto reached = std::async(std::launch::async, [&] { return base_->wait_until_reached(40s); });
  hub_.reset();  // every node sees the hub close
  ASSERT_TRUE(base_->wait_for_state(
      [](const RobotBaseState& s) { return s.link == RobotLink::reconnecting && s.reconnect_attempts >= 2; }, 5s));
  const auto health = base_->health();
  ASSERT_FALSE(health.ok());
  EXPECT_EQ(health.error().code, DeviceErrc::disconnected);
  EXPECT_NE(health.error().message.find("vcan:" + path_ + ": bus lost, reconnecting (attempt "), std::string::npos)
      << health.error().message;
  EXPECT_NE(health.error().message.find("no hub listening"), std::string::npos) << health.error().message;
  ASSERT_TRUE(eventually([&] { return (sim_->system_state().error_code & agx::error_bit::command_timeout) != 0; }, 5s));
  EXPECT_EQ(reached.wait_for(0s), std::future_status::timeout);  // waiting through the outage, not failed

  restart_hub();
  const Status result = reached.get();
  ASSERT_TRUE(result.ok()) << result.error().message;
  const RobotBaseState s = base_->state();
  EXPECT_EQ(s.link, RobotLink::up);
  EXPECT_GE(s.reconnects, 1u);
  EXPECT_EQ(s.reconnect_attempts, 0);
  EXPECT_EQ(s.odometry_rebases, 0u);
  EXPECT_GE(sim_->stats().reconnects, 1u);
  EXPECT_EQ(sim_->system_state().error_code, 0);
  // The base coasted ~0.3 m while the bus was gone. Had the driver dropped that (or reset its
  // origin), the truth would overshoot the goal by as much; differencing the cumulative 0x311
  // counters across the gap leaves only slip and drift.
  const Pose T_world_believed = T_world_odom_ * s.T_odom_base;
  EXPECT_NEAR(T_world_believed.translation().x(), 2.3, 0.03);
  EXPECT_NEAR(T_world_believed.translation().y(), 2.75, 0.03);
  expect_true_pose_near(2.3, 2.75, 30.0, 0.1, 4.0);
  EXPECT_TRUE(base_->health().ok());
}

// The base itself restarts while the bus is gone (a new simulator, standby, wheel counters
// from zero, where the old one stopped): the driver re-enables it and goes on from its last
// pose instead of reading the counters' reset as a drive backwards.
TEST_F(RobotOverCan, BaseRestartedDuringTheOutageRebasesOdometry) {
  // 0.6 m into the drive: differenced against the new base's zero counters, that would read
  // as 0.6 m backwards, and the driver would overshoot the goal by as much.
  drive_and_wait_until_moving(2.3, 2.75, 30.0, 0.6);
  auto reached = std::async(std::launch::async, [&] { return base_->wait_until_reached(40s); });
  hub_.reset();
  sim_.reset();  // powered off where it is: the true pose stays in world_
  ASSERT_TRUE(base_->wait_for_state([](const RobotBaseState& s) { return s.link == RobotLink::reconnecting; }, 5s));
  restart_hub();
  auto node = VirtualCanChannel::connect(path_);
  ASSERT_TRUE(node.ok()) << node.error().message;
  sim_node_ = std::move(node.value());
  const Pose T_world_base = world_->T_world_base();
  sim_config_.model.start = Eigen::Vector3d(T_world_base.translation().x(), T_world_base.translation().y(),
                                            rad_to_deg(yaw_of(T_world_base)));
  sim_ = std::make_unique<sim::RobotSimulator>(*sim_node_, *world_, sim_config_);

  const Status result = reached.get();
  ASSERT_TRUE(result.ok()) << result.error().message;
  const RobotBaseState s = base_->state();
  EXPECT_EQ(s.odometry_rebases, 1u);
  EXPECT_GE(s.reconnects, 1u);
  EXPECT_EQ(s.system.control_mode, agx::ControlMode::can_command);  // 0x421 re-sent
  expect_true_pose_near(2.3, 2.75, 30.0, 0.1, 4.0);
}

// The bus never comes back: within the reconnect budget the error becomes final, names the
// bus, the attempts and the cause.
TEST_F(RobotOverCan, BusThatNeverComesBackIsAFinalErrorNamingTheBus) {
  RobotBaseConfig config = base_config();
  config.reconnect_backoff = {20ms, 160ms};
  config.reconnect_timeout = 800ms;
  rebuild_base(config);
  drive_and_wait_until_moving(2.3, 2.75, 30.0);
  const auto t0 = std::chrono::steady_clock::now();
  hub_.reset();
  const Status result = base_->wait_until_reached(30s);
  const auto elapsed = std::chrono::steady_clock::now() - t0;
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.error().code, DeviceErrc::disconnected);
  const RobotBaseState s = base_->state();
  EXPECT_EQ(s.link, RobotLink::lost);
  EXPECT_EQ(s.reconnects, 0u);
  EXPECT_FALSE(s.goal_active);
  // 20, 40, 80, 160, 160, ... ms apart, the last one cut to the budget's end.
  EXPECT_GE(s.reconnect_attempts, 4);  // fewer when the machine is loaded: waits only overshoot
  EXPECT_LE(s.reconnect_attempts, 9);
  const std::string& message = result.error().message;
  EXPECT_NE(message.find("vcan:" + path_ + ": bus lost, gave up after " + std::to_string(s.reconnect_attempts) +
                         " attempts to reconnect"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("no hub listening"), std::string::npos) << message;
  EXPECT_NE(message.find("hub closed the connection"), std::string::npos) << message;
  EXPECT_NE(message.find("final"), std::string::npos) << message;
  EXPECT_GE(elapsed, 800ms);
  EXPECT_LT(elapsed, 3s);
  const auto health = base_->health();
  ASSERT_FALSE(health.ok());
  EXPECT_EQ(health.error().message, message);
  EXPECT_FALSE(drive_to_world(2.0, 2.0, 0.0).ok());
}

TEST_F(RobotOverCan, GivesUpAfterMaxReconnectAttempts) {
  RobotBaseConfig config = base_config();
  config.reconnect_backoff.initial = 10ms;
  config.max_reconnect_attempts = 3;
  config.reconnect_timeout = 60s;
  rebuild_base(config);
  ASSERT_TRUE(base_->enable().ok());
  hub_.reset();
  ASSERT_TRUE(base_->wait_for_state([](const RobotBaseState& s) { return s.link == RobotLink::lost; }, 5s));
  EXPECT_EQ(base_->state().reconnect_attempts, 3);
  const auto health = base_->health();
  ASSERT_FALSE(health.ok());
  EXPECT_NE(health.error().message.find("gave up after 3 attempts"), std::string::npos) << health.error().message;
}

// The hub comes back but the base does not (powered off): the channel reconnects, and the
// re-sync gives up at the end of the budget, saying which half failed.
TEST_F(RobotOverCan, BusBackButBaseSilentGivesUpAfterTheBudget) {
  RobotBaseConfig config = base_config();
  config.reconnect_timeout = 1500ms;
  rebuild_base(config);
  ASSERT_TRUE(base_->enable().ok());
  hub_.reset();
  sim_.reset();
  ASSERT_TRUE(base_->wait_for_state([](const RobotBaseState& s) { return s.link == RobotLink::reconnecting; }, 5s));
  restart_hub();
  ASSERT_TRUE(base_->wait_for_state([](const RobotBaseState& s) { return s.link == RobotLink::resyncing; }, 5s));
  const auto waiting = base_->health();
  ASSERT_FALSE(waiting.ok());
  EXPECT_EQ(waiting.error().code, DeviceErrc::disconnected);
  EXPECT_NE(waiting.error().message.find("bus back after"), std::string::npos) << waiting.error().message;
  ASSERT_TRUE(base_->wait_for_state([](const RobotBaseState& s) { return s.link == RobotLink::lost; }, 5s));
  EXPECT_EQ(base_->state().reconnects, 1u);
  const auto health = base_->health();
  ASSERT_FALSE(health.ok());
  EXPECT_NE(health.error().message.find("the bus came back but the base did not confirm (no 0x211 since the reconnect)"),
            std::string::npos)
      << health.error().message;
}

// The base stops at an obstacle (issue 15): the body halts at its collision radius, the
// wheels stall, and the driver turns the standing base into an obstructed drive that names
// where it stands; a drive away from the obstacle then works.
TEST_F(RobotOverCan, AWallInTheWayStopsTheBaseAndTheDriveFailsAsObstructed) {
  sim_.reset();
  auto obstacles = std::make_shared<sim::FloorObstacles>();
  obstacles->walls.push_back({"test/w0", {2.0, 0.0}, {2.0, 4.0}});
  sim_config_.obstacles = obstacles;
  sim_ = std::make_unique<sim::RobotSimulator>(*sim_node_, *world_, sim_config_);
  ASSERT_TRUE(base_->enable().ok());
  ASSERT_TRUE(drive_to_world(3.0, 2.0, 0.0).ok());
  const Status reached = base_->wait_until_reached(30s);
  ASSERT_FALSE(reached.ok());
  EXPECT_EQ(reached.error().code, make_error_code(DeviceErrc::obstructed)) << reached.error().message;
  EXPECT_NE(reached.error().message.find("the wheels did not turn: obstructed at odometry ("), std::string::npos) << reached.error().message;
  EXPECT_NE(reached.error().message.find("m short of the goal"), std::string::npos) << reached.error().message;
  const double x = world_->T_world_base().translation().x();
  EXPECT_LE(x, 2.0 - sim_config_.collision_radius + 1e-9);
  EXPECT_GT(x, 2.0 - sim_config_.collision_radius - 0.02);  // it stopped at the wall, not before
  EXPECT_EQ(sim_->stats().collisions, 1u);
  EXPECT_EQ(sim_->stats().last_contact, "test/w0");
  ASSERT_TRUE(drive_to_world(1.0, 2.5, 90.0).ok());
  const Status back = base_->wait_until_reached(30s);
  EXPECT_TRUE(back.ok()) << back.error().message;
  // It drove away from the wall (the truth differs from odometry by the fixture's drift, which
  // over two legs and ~300 deg of turning reached 0.19 m / 5.3 deg: not what this test is about).
  EXPECT_LT(world_->T_world_base().translation().x(), 2.0 - sim_config_.collision_radius - 0.4);
}

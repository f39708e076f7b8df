// RobotBase (driver) against RobotSimulator (the base) over the virtual CAN hub, one process.
// Both run on a clock 2x faster than the wall (time_scale), so each test takes seconds.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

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
    VirtualCanHubConfig hub_config;
    hub_config.path = test::unique_socket_path("robot");
    auto hub = VirtualCanHub::start(hub_config);
    ASSERT_TRUE(hub.ok()) << hub.error().message;
    hub_ = std::move(hub.value());
    for (auto* node : {&driver_node_, &sim_node_, &other_node_}) {
      auto n = VirtualCanChannel::connect(hub_config.path);
      ASSERT_TRUE(n.ok()) << n.error().message;
      *node = std::move(n.value());
    }
    ASSERT_TRUE(hub_->wait_for_nodes(3, 2s));

    sim::RobotSimulatorConfig sim_config;
    sim_config.model.start = Eigen::Vector3d(1.0, 2.0, 30.0);
    sim_config.model.odometry_drift = {2.0, 1.0};
    sim_config.wheel_slip = 0.02;
    sim_config.time_scale = kTimeScale;
    sim_config.seed = 11;
    world_ = std::make_unique<sim::WorldState>();
    sim_ = std::make_unique<sim::RobotSimulator>(*sim_node_, *world_, sim_config);
    T_world_odom_ = pose_from_xyz_yaw(1.0, 2.0, 0.0, deg_to_rad(30.0));

    RobotBaseConfig base_config;
    base_config.time_scale = kTimeScale;
    base_ = std::make_unique<RobotBase>(*driver_node_, base_config);
  }
  void TearDown() override {
    base_.reset();
    sim_.reset();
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
    ASSERT_TRUE(other_node_->send_raw(&f, size, 200ms).ok());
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

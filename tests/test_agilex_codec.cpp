// Byte-for-byte checks of the example frames in docs/devices/robot-can.md.
#include <gtest/gtest.h>

#include <array>
#include <cstring>

#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/robot/agilex_codec.hpp"

using namespace tlsbim::dev;
using namespace tlsbim::dev::agx;
using Bytes = std::array<unsigned char, 8>;

namespace {
void expect_frame(const can_frame& f, canid_t id, const Bytes& bytes) {
  EXPECT_EQ(f.can_id, id);
  EXPECT_EQ(f.len, 8);
  for (std::size_t i = 0; i < 8; ++i) EXPECT_EQ(f.data[i], bytes[i]) << "byte " << i << " of 0x" << std::hex << id;
}
can_frame frame(canid_t id, const Bytes& bytes) {
  can_frame f{};
  f.can_id = id;
  f.len = 8;
  std::memcpy(f.data, bytes.data(), 8);
  return f;
}
}  // namespace

TEST(AgilexCodec, MotionCommand0x111) {
  expect_frame(encode(MotionCommand{0.5, 0.1}), 0x111, {0x01, 0xF4, 0x00, 0x64, 0, 0, 0, 0});
  expect_frame(encode(MotionCommand{-0.25, -1.0}), 0x111, {0xFF, 0x06, 0xFC, 0x18, 0, 0, 0, 0});
  expect_frame(encode(MotionCommand{40.0, -40.0}), 0x111, {0x7F, 0xFF, 0x80, 0x00, 0, 0, 0, 0});  // saturated
  auto m = decode_motion_command(frame(0x111, {0xFF, 0x06, 0xFC, 0x18, 0, 0, 0, 0}));
  ASSERT_TRUE(m.ok());
  EXPECT_DOUBLE_EQ(m->linear_mps, -0.25);
  EXPECT_DOUBLE_EQ(m->angular_radps, -1.0);
}

TEST(AgilexCodec, ControlModeAndErrorClear) {
  expect_frame(encode(ControlModeRequest{ControlMode::can_command}), 0x421, {0x01, 0, 0, 0, 0, 0, 0, 0});
  expect_frame(encode(ErrorClear{}), 0x441, {0x00, 0, 0, 0, 0, 0, 0, 0});
  auto mode = decode_control_mode(frame(0x421, {0x01, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(mode.ok());
  EXPECT_EQ(mode->mode, ControlMode::can_command);
  auto clear = decode_error_clear(frame(0x441, {0x00, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(clear.ok());
  EXPECT_EQ(clear->code, 0x00);
}

TEST(AgilexCodec, SystemState0x211) {
  SystemState s;
  s.vehicle_state = VehicleState::normal;
  s.control_mode = ControlMode::can_command;
  s.battery_v = 26.4;
  s.error_code = error_bit::command_timeout;
  s.count = 0x2A;
  const Bytes bytes{0x00, 0x01, 0x01, 0x08, 0x02, 0x00, 0x00, 0x2A};
  expect_frame(encode(s), 0x211, bytes);
  auto d = decode_system_state(frame(0x211, {0x01, 0x00, 0x00, 0xF5, 0x00, 0x09, 0x00, 0xFF}));
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->vehicle_state, VehicleState::estop);
  EXPECT_EQ(d->control_mode, ControlMode::standby);
  EXPECT_DOUBLE_EQ(d->battery_v, 24.5);
  EXPECT_EQ(d->error_code, error_bit::battery_undervoltage_fault | error_bit::motor_comm_1);
  EXPECT_EQ(d->count, 0xFF);
}

TEST(AgilexCodec, MotionState0x221) {
  expect_frame(encode(MotionState{0.3, -0.5}), 0x221, {0x01, 0x2C, 0xFE, 0x0C, 0, 0, 0, 0});
  auto d = decode_motion_state(frame(0x221, {0x01, 0x2C, 0xFE, 0x0C, 0, 0, 0, 0}));
  ASSERT_TRUE(d.ok());
  EXPECT_DOUBLE_EQ(d->linear_mps, 0.3);
  EXPECT_DOUBLE_EQ(d->angular_radps, -0.5);
}

TEST(AgilexCodec, ActuatorState0x251To0x258) {
  ActuatorState a;
  a.motor = 2;
  a.rpm = -1200;
  a.current_a = 3.5;
  a.pulse_count = 100000;
  expect_frame(encode(a), 0x253, {0xFB, 0x50, 0x00, 0x23, 0x00, 0x01, 0x86, 0xA0});
  auto d = decode_actuator_state(frame(0x258, {0x00, 0x64, 0xFF, 0xF6, 0xFF, 0xFF, 0xFF, 0xFE}));
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->motor, 7);
  EXPECT_EQ(d->rpm, 100);
  EXPECT_DOUBLE_EQ(d->current_a, -1.0);
  EXPECT_EQ(d->pulse_count, -2);
}

TEST(AgilexCodec, Odometry0x311) {
  expect_frame(encode(Odometry{1234, -1}), 0x311, {0x00, 0x00, 0x04, 0xD2, 0xFF, 0xFF, 0xFF, 0xFF});
  auto d = decode_odometry(frame(0x311, {0x7F, 0xFF, 0xFF, 0xFF, 0x80, 0x00, 0x00, 0x00}));
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->left_mm, 2147483647);
  EXPECT_EQ(d->right_mm, -2147483647 - 1);
}

TEST(AgilexCodec, RejectsWrongIdAndLength) {
  auto wrong_id = decode_odometry(frame(0x211, {}));
  ASSERT_FALSE(wrong_id.ok());
  EXPECT_EQ(wrong_id.error().code, DeviceErrc::protocol);
  EXPECT_NE(wrong_id.error().message.find("0x211"), std::string::npos) << wrong_id.error().message;
  can_frame short_frame = frame(0x211, {});
  short_frame.len = 6;
  auto short_result = decode_system_state(short_frame);
  ASSERT_FALSE(short_result.ok());
  EXPECT_EQ(short_result.error().code, DeviceErrc::bad_frame);
  EXPECT_NE(short_result.error().message.find("length 6"), std::string::npos);
  EXPECT_FALSE(decode_actuator_state(frame(0x259, {})).ok());
}

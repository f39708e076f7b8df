#include "tlsbim/devices/robot/agilex_codec.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "tlsbim/common/hex.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev::agx {
namespace {

template <class T>
T saturate(double value) {
  const double lo = static_cast<double>(std::numeric_limits<T>::min());
  const double hi = static_cast<double>(std::numeric_limits<T>::max());
  if (std::isnan(value)) return 0;
  return static_cast<T>(std::clamp(std::round(value), lo, hi));
}

can_frame frame8(canid_t id) {
  can_frame f{};
  f.can_id = id;
  f.len = 8;
  return f;
}

void put16(can_frame& f, int at, std::uint16_t v) {
  f.data[at] = static_cast<__u8>(v >> 8);
  f.data[at + 1] = static_cast<__u8>(v & 0xFF);
}
void put32(can_frame& f, int at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) f.data[at + i] = static_cast<__u8>((v >> (24 - 8 * i)) & 0xFF);
}
std::uint16_t get16(const can_frame& f, int at) {
  return static_cast<std::uint16_t>((static_cast<unsigned>(f.data[at]) << 8) | f.data[at + 1]);
}
std::uint32_t get32(const can_frame& f, int at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 8) | f.data[at + i];
  return v;
}
std::int16_t gets16(const can_frame& f, int at) { return static_cast<std::int16_t>(get16(f, at)); }
std::int32_t gets32(const can_frame& f, int at) { return static_cast<std::int32_t>(get32(f, at)); }
void puts16(can_frame& f, int at, std::int16_t v) { put16(f, at, static_cast<std::uint16_t>(v)); }
void puts32(can_frame& f, int at, std::int32_t v) { put32(f, at, static_cast<std::uint32_t>(v)); }

std::string hex_id(canid_t id) { return hex(id & CAN_EFF_MASK, 3); }

Status check(const can_frame& f, canid_t lo, canid_t hi, const char* what) {
  const canid_t id = f.can_id & CAN_EFF_MASK;
  if ((f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0 || id < lo || id > hi) {
    return device_error(DeviceErrc::protocol, std::string("AgileX ") + what + ": frame id " + hex_id(f.can_id) +
                                                  " is not " + hex_id(lo));
  }
  if (f.len != 8) {
    return device_error(DeviceErrc::bad_frame, std::string("AgileX ") + what + " " + hex_id(id) + ": length " +
                                                   std::to_string(f.len) + ", expected 8");
  }
  return {};
}

}  // namespace

can_frame encode(const MotionCommand& m) {
  can_frame f = frame8(kMotionCommandId);
  puts16(f, 0, saturate<std::int16_t>(m.linear_mps * 1000.0));
  puts16(f, 2, saturate<std::int16_t>(m.angular_radps * 1000.0));
  return f;
}

can_frame encode(const ControlModeRequest& m) {
  can_frame f = frame8(kControlModeId);
  f.data[0] = static_cast<__u8>(m.mode);
  return f;
}

can_frame encode(const ErrorClear& m) {
  can_frame f = frame8(kErrorClearId);
  f.data[0] = m.code;
  return f;
}

can_frame encode(const SystemState& m) {
  can_frame f = frame8(kSystemStateId);
  f.data[0] = static_cast<__u8>(m.vehicle_state);
  f.data[1] = static_cast<__u8>(m.control_mode);
  put16(f, 2, saturate<std::uint16_t>(m.battery_v * 10.0));
  put16(f, 4, m.error_code);
  f.data[7] = m.count;
  return f;
}

can_frame encode(const MotionState& m) {
  can_frame f = frame8(kMotionStateId);
  puts16(f, 0, saturate<std::int16_t>(m.linear_mps * 1000.0));
  puts16(f, 2, saturate<std::int16_t>(m.angular_radps * 1000.0));
  return f;
}

can_frame encode(const ActuatorState& m) {
  can_frame f = frame8(kActuatorStateId + static_cast<canid_t>(std::clamp(m.motor, 0, kActuatorCount - 1)));
  puts16(f, 0, m.rpm);
  puts16(f, 2, saturate<std::int16_t>(m.current_a * 10.0));
  puts32(f, 4, m.pulse_count);
  return f;
}

can_frame encode(const Odometry& m) {
  can_frame f = frame8(kOdometryId);
  puts32(f, 0, m.left_mm);
  puts32(f, 4, m.right_mm);
  return f;
}

Result<MotionCommand> decode_motion_command(const can_frame& f) {
  if (auto s = check(f, kMotionCommandId, kMotionCommandId, "motion command"); !s) return s.error();
  return MotionCommand{gets16(f, 0) / 1000.0, gets16(f, 2) / 1000.0};
}

Result<ControlModeRequest> decode_control_mode(const can_frame& f) {
  if (auto s = check(f, kControlModeId, kControlModeId, "control mode"); !s) return s.error();
  return ControlModeRequest{static_cast<ControlMode>(f.data[0])};
}

Result<ErrorClear> decode_error_clear(const can_frame& f) {
  if (auto s = check(f, kErrorClearId, kErrorClearId, "error clear"); !s) return s.error();
  return ErrorClear{f.data[0]};
}

Result<SystemState> decode_system_state(const can_frame& f) {
  if (auto s = check(f, kSystemStateId, kSystemStateId, "system state"); !s) return s.error();
  SystemState m;
  m.vehicle_state = static_cast<VehicleState>(f.data[0]);
  m.control_mode = static_cast<ControlMode>(f.data[1]);
  m.battery_v = get16(f, 2) / 10.0;
  m.error_code = get16(f, 4);
  m.count = f.data[7];
  return m;
}

Result<MotionState> decode_motion_state(const can_frame& f) {
  if (auto s = check(f, kMotionStateId, kMotionStateId, "motion state"); !s) return s.error();
  return MotionState{gets16(f, 0) / 1000.0, gets16(f, 2) / 1000.0};
}

Result<ActuatorState> decode_actuator_state(const can_frame& f) {
  const canid_t last = kActuatorStateId + kActuatorCount - 1;
  if (auto s = check(f, kActuatorStateId, last, "actuator state"); !s) return s.error();
  ActuatorState m;
  m.motor = static_cast<int>((f.can_id & CAN_SFF_MASK) - kActuatorStateId);
  m.rpm = gets16(f, 0);
  m.current_a = gets16(f, 2) / 10.0;
  m.pulse_count = gets32(f, 4);
  return m;
}

Result<Odometry> decode_odometry(const can_frame& f) {
  if (auto s = check(f, kOdometryId, kOdometryId, "odometry"); !s) return s.error();
  return Odometry{gets32(f, 0), gets32(f, 4)};
}

}  // namespace tlsbim::dev::agx

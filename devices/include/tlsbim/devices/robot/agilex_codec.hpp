// AgileX protocol V2 (Scout 2.0 / Scout Mini, ugv_sdk "AGX_V2"): pure encoders and decoders
// of the CAN frames the robot base driver and its simulator use. Byte-exact, big-endian
// (Motorola), 8-byte frames, standard ids. docs/devices/robot-can.md has every layout.
#pragma once

#include <linux/can.h>

#include <cstdint>

#include "tlsbim/common/error.hpp"

namespace tlsbim::dev::agx {

inline constexpr canid_t kMotionCommandId = 0x111;  // host -> base, 50 Hz, watchdog 500 ms
inline constexpr canid_t kSystemStateId = 0x211;    // base -> host
inline constexpr canid_t kMotionStateId = 0x221;    // base -> host
inline constexpr canid_t kActuatorStateId = 0x251;  // base -> host, 0x251 + motor index (0..7)
inline constexpr int kActuatorCount = 8;
inline constexpr canid_t kOdometryId = 0x311;      // base -> host
inline constexpr canid_t kControlModeId = 0x421;   // host -> base
inline constexpr canid_t kErrorClearId = 0x441;    // host -> base

enum class VehicleState : std::uint8_t { normal = 0x00, estop = 0x01, exception = 0x02 };
enum class ControlMode : std::uint8_t { standby = 0x00, can_command = 0x01, serial = 0x02 };

// 0x211 error code bits (byte 4 high, byte 5 low).
namespace error_bit {
inline constexpr std::uint16_t battery_undervoltage_fault = 0x0001;
inline constexpr std::uint16_t battery_undervoltage_warning = 0x0002;
inline constexpr std::uint16_t rc_signal_lost = 0x0004;
inline constexpr std::uint16_t motor_comm_1 = 0x0008;  // motor driver n: 0x0008 << (n - 1), n = 1..4
inline constexpr std::uint16_t command_timeout = 0x0200;  // no 0x111 for 500 ms: base stopped
}  // namespace error_bit

struct MotionCommand {  // 0x111
  double linear_mps = 0.0;
  double angular_radps = 0.0;
};
struct ControlModeRequest {  // 0x421
  ControlMode mode = ControlMode::can_command;
};
struct ErrorClear {  // 0x441; 0x00 clears every error
  std::uint8_t code = 0x00;
};
struct SystemState {  // 0x211
  VehicleState vehicle_state = VehicleState::normal;
  ControlMode control_mode = ControlMode::standby;
  double battery_v = 0.0;
  std::uint16_t error_code = 0;
  std::uint8_t count = 0;  // rolling 0..255
};
struct MotionState {  // 0x221
  double linear_mps = 0.0;
  double angular_radps = 0.0;
};
struct ActuatorState {  // 0x251..0x258
  int motor = 0;  // 0..7
  std::int16_t rpm = 0;
  double current_a = 0.0;
  std::int32_t pulse_count = 0;
};
struct Odometry {  // 0x311: cumulative wheel travel
  std::int32_t left_mm = 0;
  std::int32_t right_mm = 0;
};

// Encoders saturate out-of-range values to the field's range and round to the nearest unit.
can_frame encode(const MotionCommand& m);
can_frame encode(const ControlModeRequest& m);
can_frame encode(const ErrorClear& m);
can_frame encode(const SystemState& m);
can_frame encode(const MotionState& m);
can_frame encode(const ActuatorState& m);
can_frame encode(const Odometry& m);

// Decoders: DeviceErrc::protocol for another id, bad_frame for a length other than 8.
Result<MotionCommand> decode_motion_command(const can_frame& f);
Result<ControlModeRequest> decode_control_mode(const can_frame& f);
Result<ErrorClear> decode_error_clear(const can_frame& f);
Result<SystemState> decode_system_state(const can_frame& f);
Result<MotionState> decode_motion_state(const can_frame& f);
Result<ActuatorState> decode_actuator_state(const can_frame& f);
Result<Odometry> decode_odometry(const can_frame& f);

}  // namespace tlsbim::dev::agx

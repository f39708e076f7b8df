// libFuzzer target for the AgileX V2 codec: any CAN frame must decode to a value or an error
// for every message type, and a decoded 0x111 command must encode back to the same payload.
// Built only with Clang and -DTLSBIM_BUILD_FUZZERS=ON.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "tlsbim/devices/robot/agilex_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace agx = tlsbim::dev::agx;
  can_frame f{};
  if (size < 5) return 0;
  std::memcpy(&f.can_id, data, 4);
  f.can_dlc = static_cast<std::uint8_t>(data[4] % 16);
  std::memcpy(f.data, data + 5, std::min<std::size_t>(size - 5, sizeof f.data));
  (void)agx::decode_control_mode(f);
  (void)agx::decode_error_clear(f);
  (void)agx::decode_system_state(f);
  (void)agx::decode_motion_state(f);
  (void)agx::decode_actuator_state(f);
  (void)agx::decode_odometry(f);
  if (auto command = agx::decode_motion_command(f); command.ok()) {
    const can_frame again = agx::encode(*command);
    if (again.can_dlc != f.can_dlc || std::memcmp(again.data, f.data, 4) != 0) __builtin_trap();
  }
  return 0;
}

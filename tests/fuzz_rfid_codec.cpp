// libFuzzer target for the ISO-Host codec: any bytes must decode to a frame or an error, and
// a decoded frame must parse (or be rejected) as every response it could be, without crashing.
// Built only with Clang and -DTLSBIM_BUILD_FUZZERS=ON (tests/devices_rfid.cmake).
#include <cstddef>
#include <cstdint>
#include <span>

#include "tlsbim/devices/rfid/iso_host_commands.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace rfid = tlsbim::dev::rfid;
  const std::span<const std::uint8_t> bytes(data, size);
  (void)rfid::declared_frame_size(bytes);
  auto frame = rfid::decode_frame(bytes);
  if (!frame.ok()) return 0;
  (void)rfid::parse_inventory_response(*frame, true);
  (void)rfid::parse_inventory_response(*frame, false);
  (void)rfid::parse_reader_info_response(*frame);
  auto again = rfid::encode_frame(*frame);  // a decoded frame encodes back to the same bytes
  if (!again.ok() || again->size() != size) __builtin_trap();
  for (std::size_t i = 0; i < size; ++i) {
    if ((*again)[i] != data[i]) __builtin_trap();
  }
  return 0;
}

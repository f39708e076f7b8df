// The reader's side of ISO-Host for one link, without I/O (docs/devices/rfid-iso-host.md):
// the complete request frames at the front of a byte buffer in, the answer frames out, as the
// FEIG reader answers — silent on a broken frame or one for another address, resynchronising
// on bytes that cannot start a frame. The RFID simulator runs one per pty or TCP client;
// tests/fuzz_outside_input.cpp fuzzes it directly.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <vector>

#include "tlsbim/devices/rfid/iso_host.hpp"
#include "tlsbim/devices/rfid/iso_host_commands.hpp"

namespace tlsbim::sim {

class IsoHostResponder {
 public:
  // The tags in the field now, one call per inventory (0x01 without MORE).
  using ReadField = std::function<std::vector<dev::rfid::Transponder>()>;

  IsoHostResponder(std::uint8_t address, dev::rfid::ReaderInfo info, std::size_t page_size, ReadField read_field)
      : address_(address), info_(info), page_size_(page_size), read_field_(std::move(read_field)) {}

  // Consumes every complete frame at the front of `in` (an incomplete one stays); returns the
  // encoded answers in order.
  std::vector<dev::rfid::Bytes> serve(dev::rfid::Bytes& in);

 private:
  dev::rfid::Bytes answer(const dev::rfid::Frame& request);
  dev::rfid::Bytes inventory(const dev::rfid::Frame& request);

  std::uint8_t address_;
  dev::rfid::ReaderInfo info_;
  std::size_t page_size_;
  ReadField read_field_;
  std::deque<dev::rfid::Transponder> pending_;  // data sets still to page out after 0x94
};

}  // namespace tlsbim::sim

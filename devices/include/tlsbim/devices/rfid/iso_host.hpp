// FEIG ISO-Host protocol frames (docs/devices/rfid-iso-host.md), a pure codec:
//   standard  [LEN][COM-ADR][CMD][payload...][CRC16 LSB][CRC16 MSB]            LEN = whole frame, 5..255
//   advanced  [0x02][LEN MSB][LEN LSB][COM-ADR][CMD][payload...][CRC LSB][CRC MSB]  LEN = whole frame
// CRC16: CCITT polynomial reflected (0x8408), preset 0xFFFF, over every byte before the CRC.
// A response's payload starts with its STATUS byte.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "tlsbim/common/error.hpp"

namespace tlsbim::dev::rfid {

using Bytes = std::vector<std::uint8_t>;

enum class FrameKind { standard, advanced };

inline constexpr std::uint8_t kStx = 0x02;
inline constexpr std::uint8_t kBroadcastAddress = 0xFF;  // every reader answers to 255
inline constexpr std::size_t kMinStandardFrame = 5;      // LEN ADR CMD CRC CRC
inline constexpr std::size_t kMaxStandardFrame = 255;
inline constexpr std::size_t kMinAdvancedFrame = 7;      // STX LEN LEN ADR CMD CRC CRC
inline constexpr std::size_t kMaxAdvancedFrame = 65535;

struct Frame {
  FrameKind kind = FrameKind::standard;
  std::uint8_t address = kBroadcastAddress;
  std::uint8_t command = 0;
  Bytes payload;  // between CMD and CRC; STATUS first in a response
};

// CRC16 of the bytes (poly 0x8408 reflected, preset 0xFFFF, no final xor).
std::uint16_t crc16(std::span<const std::uint8_t> bytes) noexcept;

// The frame's bytes; an error when the payload does not fit the frame kind.
Result<Bytes> encode_frame(const Frame& frame);

// The total size the frame starting with `prefix` declares, as soon as the prefix tells
// (1 byte for a standard frame, 3 for an advanced one); nullopt while it cannot.
std::optional<std::size_t> declared_frame_size(std::span<const std::uint8_t> prefix) noexcept;

// Decodes exactly one frame (standard or advanced, told by the first byte). Errors are
// DeviceErrc::bad_frame: too short, truncated, trailing bytes, bad length, CRC mismatch.
Result<Frame> decode_frame(std::span<const std::uint8_t> bytes);

}  // namespace tlsbim::dev::rfid

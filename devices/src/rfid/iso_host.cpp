#include "tlsbim/devices/rfid/iso_host.hpp"

#include <cstdio>
#include <string>

#include "tlsbim/common/hex.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev::rfid {
namespace {

std::string hex16(std::uint16_t v) { return hex(v, 4); }

void append_crc(Bytes& bytes) {
  const std::uint16_t crc = crc16(bytes);
  bytes.push_back(static_cast<std::uint8_t>(crc & 0xFF));
  bytes.push_back(static_cast<std::uint8_t>(crc >> 8));
}

}  // namespace

std::uint16_t crc16(std::span<const std::uint8_t> bytes) noexcept {
  std::uint16_t crc = 0xFFFF;
  for (const std::uint8_t b : bytes) {
    crc = static_cast<std::uint16_t>(crc ^ b);
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 1u) ? static_cast<std::uint16_t>((crc >> 1) ^ 0x8408u) : static_cast<std::uint16_t>(crc >> 1);
    }
  }
  return crc;
}

Result<Bytes> encode_frame(const Frame& frame) {
  Bytes out;
  if (frame.kind == FrameKind::standard) {
    const std::size_t size = kMinStandardFrame + frame.payload.size();
    if (size > kMaxStandardFrame) {
      return device_error(DeviceErrc::bad_frame, "ISO-Host standard frame of " + std::to_string(size) +
                                                     " bytes exceeds 255; use an advanced frame");
    }
    out.reserve(size);
    out.push_back(static_cast<std::uint8_t>(size));
  } else {
    const std::size_t size = kMinAdvancedFrame + frame.payload.size();
    if (size > kMaxAdvancedFrame) {
      return device_error(DeviceErrc::bad_frame, "ISO-Host advanced frame of " + std::to_string(size) + " bytes exceeds 65535");
    }
    out.reserve(size);
    out.push_back(kStx);
    out.push_back(static_cast<std::uint8_t>(size >> 8));
    out.push_back(static_cast<std::uint8_t>(size & 0xFF));
  }
  out.push_back(frame.address);
  out.push_back(frame.command);
  out.insert(out.end(), frame.payload.begin(), frame.payload.end());
  append_crc(out);
  return out;
}

std::optional<std::size_t> declared_frame_size(std::span<const std::uint8_t> prefix) noexcept {
  if (prefix.empty()) return std::nullopt;
  if (prefix[0] != kStx) return prefix[0];
  if (prefix.size() < 3) return std::nullopt;
  return (static_cast<std::size_t>(prefix[1]) << 8) | prefix[2];
}

Result<Frame> decode_frame(std::span<const std::uint8_t> bytes) {
  if (bytes.empty()) return device_error(DeviceErrc::bad_frame, "ISO-Host frame is empty");
  Frame frame;
  frame.kind = bytes[0] == kStx ? FrameKind::advanced : FrameKind::standard;
  const bool advanced = frame.kind == FrameKind::advanced;
  const std::size_t min_size = advanced ? kMinAdvancedFrame : kMinStandardFrame;
  const auto declared = declared_frame_size(bytes);
  if (!declared) {
    return device_error(DeviceErrc::bad_frame, "ISO-Host advanced frame truncated in its header: " + std::to_string(bytes.size()) + " bytes");
  }
  const char* kind = advanced ? "advanced" : "standard";
  if (*declared < min_size) {
    return device_error(DeviceErrc::bad_frame, std::string("ISO-Host ") + kind + " frame declares " + std::to_string(*declared) +
                                                   " bytes, below the minimum " + std::to_string(min_size));
  }
  if (bytes.size() < *declared) {
    return device_error(DeviceErrc::bad_frame, std::string("ISO-Host ") + kind + " frame truncated: " + std::to_string(bytes.size()) +
                                                   " of " + std::to_string(*declared) + " bytes");
  }
  if (bytes.size() > *declared) {
    return device_error(DeviceErrc::bad_frame, std::string("ISO-Host ") + kind + " frame of " + std::to_string(*declared) + " bytes followed by " +
                                                   std::to_string(bytes.size() - *declared) + " stray bytes");
  }
  const std::size_t n = *declared;
  const std::uint16_t got = static_cast<std::uint16_t>(bytes[n - 2] | (bytes[n - 1] << 8));
  const std::uint16_t want = crc16(bytes.first(n - 2));
  if (got != want) {
    return device_error(DeviceErrc::bad_frame, std::string("ISO-Host ") + kind + " frame CRC mismatch: frame carries " + hex16(got) +
                                                   ", its bytes give " + hex16(want));
  }
  const std::size_t head = advanced ? 3 : 1;
  frame.address = bytes[head];
  frame.command = bytes[head + 1];
  frame.payload.assign(bytes.begin() + static_cast<std::ptrdiff_t>(head + 2), bytes.begin() + static_cast<std::ptrdiff_t>(n - 2));
  return frame;
}

}  // namespace tlsbim::dev::rfid

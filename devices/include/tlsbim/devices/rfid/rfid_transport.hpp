// How an RfidReader talks to its reader: one request frame out, one answer frame back.
// Serial (termios), TCP and USB (libusb bulk) implement it; tests inject their own.
#pragma once

#include <chrono>
#include <span>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/devices/rfid/iso_host.hpp"

namespace tlsbim::dev::rfid {

class RfidTransport {
 public:
  virtual ~RfidTransport() = default;

  // Drops stale input, sends `request` and returns the bytes of one answer, delimited by the
  // length its header declares or, when the bytes stop, by the inter-byte gap (then it is
  // short and decode_frame says "truncated"). DeviceErrc::timeout when no byte arrives within
  // `timeout`; disconnected or io when the link fails.
  virtual Result<Bytes> transact(std::span<const std::uint8_t> request, std::chrono::milliseconds timeout) = 0;

  // The frame kind this link carries requests in (standard on serial and USB, advanced on TCP).
  virtual FrameKind frame_kind() const = 0;

  // Where the reader is, for messages: "/dev/ttyUSB0", "tcp 10.0.0.5:10001", "usb 0ab1:0002".
  virtual std::string endpoint() const = 0;
};

}  // namespace tlsbim::dev::rfid

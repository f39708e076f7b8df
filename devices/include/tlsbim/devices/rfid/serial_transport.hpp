// ISO-Host standard frames over a serial line (RS-232/RS-485, USB-serial, a pseudo-terminal):
// termios raw, 38400 baud 8E1 by default (FEIG readers' factory setting).
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "tlsbim/devices/rfid/rfid_transport.hpp"

namespace tlsbim::dev::rfid {

struct SerialConfig {
  std::string path;                     // "/dev/ttyUSB0", a pty slave
  int baud = 38400;                     // 9600, 19200, 38400, 57600, 115200, 230400
  char parity = 'E';                    // 'N', 'E' or 'O'
  int data_bits = 8;                    // 7 or 8
  int stop_bits = 1;                    // 1 or 2
  std::chrono::milliseconds inter_byte_timeout{20};  // a gap this long ends a frame
};

class SerialTransport final : public RfidTransport {
 public:
  // Opens and configures the port; DeviceErrc::not_available when it does not exist.
  static Result<std::unique_ptr<SerialTransport>> open(const SerialConfig& config);
  ~SerialTransport() override;
  SerialTransport(const SerialTransport&) = delete;
  SerialTransport& operator=(const SerialTransport&) = delete;

  Result<Bytes> transact(std::span<const std::uint8_t> request, std::chrono::milliseconds timeout) override;
  FrameKind frame_kind() const override { return FrameKind::standard; }
  std::string endpoint() const override { return config_.path; }

 private:
  SerialTransport(SerialConfig config, int fd) : config_(std::move(config)), fd_(fd) {}
  SerialConfig config_;
  int fd_ = -1;
};

}  // namespace tlsbim::dev::rfid

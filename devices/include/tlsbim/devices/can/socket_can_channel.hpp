// SocketCAN: a PF_CAN raw socket bound to a kernel CAN interface (can0, vcan0). Receive
// filters (CAN_RAW_FILTER) and error frames (CAN_RAW_ERR_FILTER) are set at open; an error
// frame comes back from receive() as a DeviceErrc::device_fault naming the error classes.
// Where the kernel has no PF_CAN (no can module, containers), open() fails with
// DeviceErrc::not_available and says so.
#pragma once

#include <linux/can.h>

#include <memory>
#include <string>
#include <vector>

#include "tlsbim/devices/can/can_channel.hpp"

namespace tlsbim::dev {

struct SocketCanConfig {
  std::string interface = "can0";
  std::vector<can_filter> filters;      // empty: receive every frame
  can_err_mask_t error_mask = CAN_ERR_MASK;  // error classes reported; 0 = none
};

class SocketCanChannel final : public CanChannel {
 public:
  static Result<std::unique_ptr<SocketCanChannel>> open(const SocketCanConfig& config);
  ~SocketCanChannel() override;
  SocketCanChannel(const SocketCanChannel&) = delete;
  SocketCanChannel& operator=(const SocketCanChannel&) = delete;

  Status send(const can_frame& frame, std::chrono::milliseconds timeout) override;
  Result<can_frame> receive(std::chrono::milliseconds timeout) override;
  std::string name() const override { return interface_; }

 private:
  SocketCanChannel(int fd, std::string interface) : fd_(fd), interface_(std::move(interface)) {}
  int fd_;
  std::string interface_;
};

// "bus-off, controller problem" for an error frame's class bits (linux/can/error.h). Pure.
std::string describe_can_error_frame(const can_frame& frame);

}  // namespace tlsbim::dev

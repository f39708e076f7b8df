// SocketCAN: a PF_CAN raw socket bound to a kernel CAN interface (can0, vcan0). Receive
// filters (CAN_RAW_FILTER) and error frames (CAN_RAW_ERR_FILTER) are set at open; an error
// frame comes back from receive() as a DeviceErrc::device_fault naming the error classes.
// Where the kernel has no PF_CAN (no can module, containers), open() fails with
// DeviceErrc::not_available and says so. An interface that goes down or away (ip link set
// down, a USB adapter unplugged) makes send/receive fail with DeviceErrc::disconnected;
// reconnect() opens and binds a new socket on the same interface with the same filters.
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
  // not_available while the interface does not exist (again); the descriptor number stays
  // the same, the new socket is swapped in under it.
  Status reconnect() override;

 private:
  SocketCanChannel(int fd, SocketCanConfig config)
      : fd_(fd), config_(std::move(config)), interface_(config_.interface) {}
  const int fd_;  // never changes: reconnect() swaps the socket behind it (dup3)
  SocketCanConfig config_;
  std::string interface_;
};

// The DeviceErrc for an errno from a PF_CAN socket call: disconnected for the interface
// going down or away (ENETDOWN, ENODEV, ENXIO), io otherwise. Pure.
DeviceErrc socket_can_errno_code(int err);

// "bus-off, controller problem" for an error frame's class bits (linux/can/error.h). Pure.
std::string describe_can_error_frame(const can_frame& frame);

}  // namespace tlsbim::dev

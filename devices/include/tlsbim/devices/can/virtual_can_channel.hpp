// A node on the virtual CAN bus: an AF_UNIX SOCK_SEQPACKET connection to a VirtualCanHub's
// socket path. One datagram = one struct can_frame. Thread-safe for one sender and one
// receiver at a time (send and receive may run concurrently from different threads), and
// reconnect() may run beside either.
#pragma once

#include <memory>
#include <string>

#include "tlsbim/devices/can/can_channel.hpp"

namespace tlsbim::dev {

class VirtualCanChannel final : public CanChannel {
 public:
  // Connects to the hub at `path`; DeviceErrc::not_available when nothing listens there.
  static Result<std::unique_ptr<VirtualCanChannel>> connect(const std::string& path);
  ~VirtualCanChannel() override;
  VirtualCanChannel(const VirtualCanChannel&) = delete;
  VirtualCanChannel& operator=(const VirtualCanChannel&) = delete;

  Status send(const can_frame& frame, std::chrono::milliseconds timeout) override;
  Result<can_frame> receive(std::chrono::milliseconds timeout) override;
  std::string name() const override { return "vcan:" + path_; }
  // Connects again to the same path (a hub restarted there); not_available while none
  // listens. The descriptor number stays the same: the new connection is swapped in under it.
  Status reconnect() override;

  // Sends raw bytes as one datagram (tests: garbage on the bus).
  Status send_raw(const void* data, std::size_t size, std::chrono::milliseconds timeout);

 private:
  VirtualCanChannel(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  Status wait(short events, std::chrono::milliseconds timeout, const char* what);
  const int fd_;  // never changes: reconnect() swaps the socket behind it (dup3)
  std::string path_;
};

}  // namespace tlsbim::dev

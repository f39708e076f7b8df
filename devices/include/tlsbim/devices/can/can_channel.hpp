// A CAN channel: sends and receives classic CAN frames (struct can_frame, linux/can.h) with a
// deadline on every wait. Implementations: SocketCanChannel (a real interface such as can0)
// and VirtualCanChannel (a node on the user-space virtual bus, VirtualCanHub). Drivers take a
// CanChannel& so that tests run them against the virtual bus. Errors are DeviceErrc values
// whose message names the interface or socket path. A channel whose endpoint went away (hub
// restarted, interface down or unplugged) comes back with reconnect(); drivers keep the same
// CanChannel& and retry it with back-off (RobotBase).
#pragma once

#include <linux/can.h>

#include <chrono>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev {

class CanChannel {
 public:
  virtual ~CanChannel() = default;

  // Queues one frame; DeviceErrc::timeout when the channel cannot take it within `timeout`.
  virtual Status send(const can_frame& frame, std::chrono::milliseconds timeout) = 0;
  // The next frame; DeviceErrc::timeout when none arrives within `timeout`, bad_frame for a
  // datagram that is not one can_frame, device_fault for a bus error frame.
  virtual Result<can_frame> receive(std::chrono::milliseconds timeout) = 0;
  // "can0", "vcan:/tmp/bus.sock": for messages.
  virtual std::string name() const = 0;
  // Drops the connection and opens it again to the same endpoint (socket path; interface with
  // its filters). ok: frames flow again; not_available: the endpoint is still gone (retry
  // later). Safe while another thread sends or receives on the channel: that call finishes on
  // the old connection or the new one. The default says the channel cannot reconnect, so that
  // a transport without the ability still compiles and its driver gives up cleanly.
  virtual Status reconnect();
};

// A data frame with a standard 11-bit id and up to 8 bytes of payload (the rest zero).
can_frame make_can_frame(canid_t id, const unsigned char* data, std::size_t length);

}  // namespace tlsbim::dev

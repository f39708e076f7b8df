// The one place where a station config's endpoints become transports and drivers (issue 15):
// a virtual CAN bus or a SocketCAN interface for the base, a pty/tty, TCP or USB link for the
// RFID reader, Modbus TCP plus its data stream for the scanner.
#pragma once

#include <functional>
#include <memory>

#include "tlsbim/acquisition/station_config.hpp"
#include "tlsbim/acquisition/station_devices.hpp"
#include "tlsbim/common/clock.hpp"
#include "tlsbim/devices/can/can_channel.hpp"

namespace tlsbim::app {

// What a process adds to the station config's endpoints: the clock every driver waits on
// (null: the host's), and for a base simulated in this process the node on its bus.
struct DeviceWiring {
  Clock* clock = nullptr;
  std::function<Result<std::unique_ptr<dev::CanChannel>>()> open_can_bus;  // empty: the config's
};

std::unique_ptr<acq::StationDevices> make_station_devices(const acq::StationConfig& config, DeviceWiring wiring = {});

}  // namespace tlsbim::app

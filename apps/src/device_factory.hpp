// The one place where a station config's endpoints become transports and drivers (issue 15):
// a virtual CAN bus or a SocketCAN interface for the base, a pty/tty, TCP or USB link for the
// RFID reader, Modbus TCP plus its data stream for the scanner.
#pragma once

#include <memory>

#include "tlsbim/acquisition/station_config.hpp"
#include "tlsbim/acquisition/station_devices.hpp"

namespace tlsbim::app {

std::unique_ptr<acq::StationDevices> make_station_devices(const acq::StationConfig& config);

}  // namespace tlsbim::app

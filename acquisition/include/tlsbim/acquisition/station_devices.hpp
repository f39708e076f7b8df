// The devices of a station as the scan session opens them (issue 15). Each call opens a new
// link and a new driver over it, the driver owning its transport; a reconnect is another
// call. The session sees only the narrow device interfaces (mobile_base.hpp, tls_unit.hpp,
// tag_reader.hpp); which transport serves an endpoint (virtual CAN or SocketCAN, a pty, TCP
// or USB reader) is wired in one place, apps/src/device_factory.cpp, and a test may pass its
// own devices.
#pragma once

#include <memory>

#include "tlsbim/common/error.hpp"
#include "tlsbim/devices/rfid/tag_reader.hpp"
#include "tlsbim/devices/robot/mobile_base.hpp"
#include "tlsbim/devices/tls/tls_unit.hpp"

namespace tlsbim::acq {

class StationDevices {
 public:
  virtual ~StationDevices() = default;
  virtual Result<std::unique_ptr<dev::MobileBase>> open_base() = 0;
  // The session opens a second one while a scan runs, to watch its progress.
  virtual Result<std::unique_ptr<dev::tls::TlsUnit>> open_scanner() = 0;
  virtual Result<std::unique_ptr<dev::rfid::TagReader>> open_tag_reader() = 0;
};

}  // namespace tlsbim::acq

#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev {
namespace {

class DeviceCategory final : public std::error_category {
 public:
  const char* name() const noexcept override { return "tlsbim.device"; }
  std::string message(int value) const override {
    switch (static_cast<DeviceErrc>(value)) {
      case DeviceErrc::timeout: return "device did not answer in time";
      case DeviceErrc::disconnected: return "device disconnected";
      case DeviceErrc::not_available: return "device or transport not available";
      case DeviceErrc::bad_frame: return "malformed frame";
      case DeviceErrc::protocol: return "protocol violation";
      case DeviceErrc::device_fault: return "device reports a fault";
      case DeviceErrc::busy: return "device busy";
      case DeviceErrc::io: return "input/output error";
      case DeviceErrc::obstructed: return "device obstructed";
    }
    return "device error";
  }
};

}  // namespace

const std::error_category& device_category() noexcept {
  static const DeviceCategory category;
  return category;
}

std::error_code make_error_code(DeviceErrc e) noexcept { return {static_cast<int>(e), device_category()}; }

}  // namespace tlsbim::dev

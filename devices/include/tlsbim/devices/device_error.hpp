// Device errors: std::error_code values in the "tlsbim.device" category, each with a message
// an operator can act on (which device, which endpoint, what to check).
#pragma once

#include <string>
#include <system_error>

#include "tlsbim/common/error.hpp"

namespace tlsbim::dev {

enum class DeviceErrc {
  timeout = 1,         // no answer within the deadline
  disconnected,        // the peer closed the link
  not_available,       // the endpoint or address family does not exist here
  bad_frame,           // framing, length or checksum wrong
  protocol,            // a well-formed answer that breaks the protocol
  device_fault,        // the device reports an error state
  busy,                // the device refuses because it is doing something else
  io,                  // the OS refused
  obstructed,          // the device cannot do it where it is (a base commanded to move does not move)
};

const std::error_category& device_category() noexcept;
std::error_code make_error_code(DeviceErrc e) noexcept;

inline Error device_error(DeviceErrc e, std::string message) { return {make_error_code(e), std::move(message)}; }

}  // namespace tlsbim::dev

template <>
struct std::is_error_code_enum<tlsbim::dev::DeviceErrc> : std::true_type {};

#include "tlsbim/acquisition/retry.hpp"

#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::acq {

FailureClass failure_class(const Error& error) {
  if (error.code.category() == dev::device_category()) {
    return error.code == dev::DeviceErrc::obstructed ? FailureClass::fail_station : FailureClass::retry;
  }
  return FailureClass::fail_session;
}

const char* failure_class_name(FailureClass c) {
  switch (c) {
    case FailureClass::retry: return "retry";
    case FailureClass::fail_station: return "fail the station";
    case FailureClass::fail_session: return "fail the session";
  }
  return "?";
}

}  // namespace tlsbim::acq

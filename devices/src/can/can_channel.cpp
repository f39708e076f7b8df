#include "tlsbim/devices/can/can_channel.hpp"

#include <algorithm>
#include <cstring>

namespace tlsbim::dev {

Status CanChannel::reconnect() {
  return device_error(DeviceErrc::not_available, name() + ": this CAN transport cannot reconnect");
}

can_frame make_can_frame(canid_t id, const unsigned char* data, std::size_t length) {
  can_frame frame{};
  const std::size_t n = std::min<std::size_t>(length, CAN_MAX_DLEN);
  frame.can_id = id & CAN_SFF_MASK;
  frame.len = static_cast<__u8>(n);
  if (n > 0) std::memcpy(frame.data, data, n);
  return frame;
}

}  // namespace tlsbim::dev

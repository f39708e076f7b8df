#include "tlsbim/devices/can/socket_can_channel.hpp"

#include <fcntl.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "poll_wait.hpp"

namespace tlsbim::dev {
namespace {

std::string errno_text(int err) { return std::strerror(err); }

Error os_error(const std::string& interface, const std::string& what, int err) {
  const DeviceErrc code = socket_can_errno_code(err);
  const char* hint = code == DeviceErrc::disconnected ? " (interface down or gone; ip link show)" : "";
  return device_error(code, "SocketCAN " + interface + ": " + what + ": " + errno_text(err) + hint);
}

// A PF_CAN raw socket bound to the configured interface with its filters, or why not.
Result<int> open_socket(const SocketCanConfig& config) {
  const std::string& ifname = config.interface;
  if (ifname.empty() || ifname.size() >= IFNAMSIZ) {
    return device_error(DeviceErrc::not_available,
                        "SocketCAN: interface name '" + ifname + "' is empty or longer than " +
                            std::to_string(IFNAMSIZ - 1) + " characters");
  }
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT || err == EPROTONOSUPPORT) {
      return device_error(DeviceErrc::not_available,
                          "SocketCAN: address family PF_CAN not available on this system (is the can "
                          "kernel module loaded? modprobe can_raw) while opening " + ifname);
    }
    return os_error(ifname, "socket(PF_CAN, SOCK_RAW, CAN_RAW)", err);
  }
  auto fail = [&](Error e) -> Result<int> {
    ::close(fd);
    return e;
  };
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, ifname.c_str(), ifname.size() + 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    const int err = errno;
    if (err == ENODEV) {
      return fail(device_error(DeviceErrc::not_available,
                               "SocketCAN " + ifname + ": no such interface (ip link show; for a test bus: "
                               "ip link add dev " + ifname + " type vcan)"));
    }
    return fail(os_error(ifname, "ioctl(SIOCGIFINDEX)", err));
  }
  if (!config.filters.empty()) {
    const auto size = static_cast<socklen_t>(config.filters.size() * sizeof(can_filter));
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, config.filters.data(), size) < 0) {
      return fail(os_error(ifname, "setsockopt(CAN_RAW_FILTER)", errno));
    }
  }
  const can_err_mask_t mask = config.error_mask;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof(mask)) < 0) {
    return fail(os_error(ifname, "setsockopt(CAN_RAW_ERR_FILTER)", errno));
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) < 0) {
    return fail(os_error(ifname, "bind", errno));
  }
  return fd;
}

}  // namespace

DeviceErrc socket_can_errno_code(int err) {
  return (err == ENETDOWN || err == ENODEV || err == ENXIO) ? DeviceErrc::disconnected : DeviceErrc::io;
}

Result<std::unique_ptr<SocketCanChannel>> SocketCanChannel::open(const SocketCanConfig& config) {
  auto fd = open_socket(config);
  if (!fd) return fd.error();
  return std::unique_ptr<SocketCanChannel>(new SocketCanChannel(*fd, config));
}

Status SocketCanChannel::reconnect() {
  auto fd = open_socket(config_);
  if (!fd) return fd.error();
  // dup3 replaces the socket behind fd_ atomically: a send or receive on another thread
  // never sees a closed or reused descriptor number.
  if (::dup3(*fd, fd_, O_CLOEXEC) < 0) {
    const int err = errno;
    ::close(*fd);
    return device_error(DeviceErrc::io, "SocketCAN " + interface_ + ": dup3: " + errno_text(err));
  }
  ::close(*fd);
  return {};
}

SocketCanChannel::~SocketCanChannel() { ::close(fd_); }

Status SocketCanChannel::send(const can_frame& frame, std::chrono::milliseconds timeout) {
  short revents = 0;
  const int rc = detail::poll_one(fd_, POLLOUT, timeout, &revents);
  if (rc < 0) return os_error(interface_, "poll", errno);
  if (rc == 0) {
    return device_error(DeviceErrc::timeout, "SocketCAN " + interface_ + ": transmit queue full for " +
                                                 std::to_string(timeout.count()) + " ms (bus off? no ACK?)");
  }
  const ssize_t n = ::send(fd_, &frame, sizeof(frame), MSG_DONTWAIT);
  if (n < 0) return os_error(interface_, "send", errno);
  if (static_cast<std::size_t>(n) != sizeof(frame)) {
    return device_error(DeviceErrc::io, "SocketCAN " + interface_ + ": short write");
  }
  return {};
}

Result<can_frame> SocketCanChannel::receive(std::chrono::milliseconds timeout) {
  short revents = 0;
  const int rc = detail::poll_one(fd_, POLLIN, timeout, &revents);
  if (rc < 0) return os_error(interface_, "poll", errno);
  if (rc == 0) {
    return device_error(DeviceErrc::timeout, "SocketCAN " + interface_ + ": no frame within " +
                                                 std::to_string(timeout.count()) + " ms");
  }
  can_frame frame{};
  const ssize_t n = ::recv(fd_, &frame, sizeof(frame), MSG_DONTWAIT);
  if (n < 0) return os_error(interface_, "recv", errno);
  if (static_cast<std::size_t>(n) != sizeof(frame)) {
    return device_error(DeviceErrc::bad_frame, "SocketCAN " + interface_ + ": read " + std::to_string(n) +
                                                   " bytes, expected one can_frame (16)");
  }
  if ((frame.can_id & CAN_ERR_FLAG) != 0) {
    return device_error(DeviceErrc::device_fault,
                        "SocketCAN " + interface_ + ": error frame: " + describe_can_error_frame(frame));
  }
  return frame;
}

std::string describe_can_error_frame(const can_frame& frame) {
  static constexpr struct {
    canid_t bit;
    const char* text;
  } kClasses[] = {
      {CAN_ERR_TX_TIMEOUT, "TX timeout"},   {CAN_ERR_LOSTARB, "lost arbitration"},
      {CAN_ERR_CRTL, "controller problem"}, {CAN_ERR_PROT, "protocol violation"},
      {CAN_ERR_TRX, "transceiver status"},  {CAN_ERR_ACK, "no ACK on transmission"},
      {CAN_ERR_BUSOFF, "bus-off"},          {CAN_ERR_BUSERROR, "bus error"},
      {CAN_ERR_RESTARTED, "controller restarted"},
  };
  std::string text;
  for (const auto& c : kClasses) {
    if ((frame.can_id & c.bit) == 0) continue;
    if (!text.empty()) text += ", ";
    text += c.text;
  }
  return text.empty() ? "unspecified error class" : text;
}

}  // namespace tlsbim::dev

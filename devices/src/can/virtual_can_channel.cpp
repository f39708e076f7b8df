#include "tlsbim/devices/can/virtual_can_channel.hpp"

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "poll_wait.hpp"

namespace tlsbim::dev {

namespace {

// A SEQPACKET socket connected to the hub at `path`, or why not.
Result<int> connect_socket(const std::string& path) {
  sockaddr_un addr{};
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return device_error(DeviceErrc::not_available, "virtual CAN: socket path '" + path +
                                                       "' is empty or longer than " +
                                                       std::to_string(sizeof(addr.sun_path) - 1) + " bytes");
  }
  const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    return device_error(DeviceErrc::io, "virtual CAN " + path + ": socket: " + std::strerror(errno));
  }
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) < 0) {
    const int err = errno;
    ::close(fd);
    return device_error(DeviceErrc::not_available,
                        "virtual CAN " + path + ": no hub listening (" + std::strerror(err) + ")");
  }
  return fd;
}

}  // namespace

Result<std::unique_ptr<VirtualCanChannel>> VirtualCanChannel::connect(const std::string& path) {
  auto fd = connect_socket(path);
  if (!fd) return fd.error();
  return std::unique_ptr<VirtualCanChannel>(new VirtualCanChannel(*fd, path));
}

Status VirtualCanChannel::reconnect() {
  auto fd = connect_socket(path_);
  if (!fd) return fd.error();
  // dup3 replaces the socket behind fd_ atomically. Closing fd_ and storing a new number
  // instead would let a send or receive on another thread hit a closed descriptor, or one
  // the process has meanwhile reused for something else.
  if (::dup3(*fd, fd_, O_CLOEXEC) < 0) {
    const int err = errno;
    ::close(*fd);
    return device_error(DeviceErrc::io, "virtual CAN " + path_ + ": dup3: " + std::strerror(err));
  }
  ::close(*fd);  // the connection lives on as fd_
  return {};
}

VirtualCanChannel::~VirtualCanChannel() { ::close(fd_); }

Status VirtualCanChannel::wait(short events, std::chrono::milliseconds timeout, const char* what) {
  short revents = 0;
  const int rc = detail::poll_one(fd_, events, timeout, &revents);
  if (rc < 0) return device_error(DeviceErrc::io, "virtual CAN " + path_ + ": poll: " + std::strerror(errno));
  if (rc == 0) {
    return device_error(DeviceErrc::timeout, "virtual CAN " + path_ + ": " + what + " within " +
                                                 std::to_string(timeout.count()) + " ms");
  }
  if ((revents & (events | POLLHUP)) == POLLHUP || (revents & (POLLERR | POLLNVAL)) != 0) {
    return device_error(DeviceErrc::disconnected, "virtual CAN " + path_ + ": hub closed the connection");
  }
  return {};
}

Status VirtualCanChannel::send(const can_frame& frame, std::chrono::milliseconds timeout) {
  return send_raw(&frame, sizeof(frame), timeout);
}

Status VirtualCanChannel::send_raw(const void* data, std::size_t size, std::chrono::milliseconds timeout) {
  // Try first, wait only when the socket is full: one system call per frame on a free bus.
  ssize_t n = ::send(fd_, data, size, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n < 0 && errno == EAGAIN) {
    if (auto s = wait(POLLOUT, timeout, "could not send (hub not reading)"); !s) return s;
    n = ::send(fd_, data, size, MSG_DONTWAIT | MSG_NOSIGNAL);
  }
  if (n < 0) {
    const int err = errno;
    if (err == EPIPE || err == ECONNRESET) {
      return device_error(DeviceErrc::disconnected, "virtual CAN " + path_ + ": hub closed the connection");
    }
    return device_error(DeviceErrc::io, "virtual CAN " + path_ + ": send: " + std::strerror(err));
  }
  return {};
}

Result<can_frame> VirtualCanChannel::receive(std::chrono::milliseconds timeout) {
  unsigned char buffer[sizeof(can_frame) + 64];
  ssize_t n = ::recv(fd_, buffer, sizeof(buffer), MSG_DONTWAIT);  // a frame already queued: no poll
  if (n < 0 && errno == EAGAIN) {
    if (auto s = wait(POLLIN, timeout, "no frame"); !s) return s.error();
    n = ::recv(fd_, buffer, sizeof(buffer), MSG_DONTWAIT);
  }
  if (n < 0) {
    const int err = errno;
    if (err == EAGAIN) return device_error(DeviceErrc::timeout, "virtual CAN " + path_ + ": no frame");
    // A hub that closes while our frames wait unread in its socket resets the connection.
    if (err == ECONNRESET || err == EPIPE) {
      return device_error(DeviceErrc::disconnected, "virtual CAN " + path_ + ": hub closed the connection");
    }
    return device_error(DeviceErrc::io, "virtual CAN " + path_ + ": recv: " + std::strerror(err));
  }
  if (n == 0) return device_error(DeviceErrc::disconnected, "virtual CAN " + path_ + ": hub closed the connection");
  if (static_cast<std::size_t>(n) != sizeof(can_frame)) {
    return device_error(DeviceErrc::bad_frame, "virtual CAN " + path_ + ": datagram of " + std::to_string(n) +
                                                   " bytes, expected one can_frame (16)");
  }
  can_frame frame{};
  std::memcpy(&frame, buffer, sizeof(frame));
  if (frame.len > CAN_MAX_DLEN) {
    return device_error(DeviceErrc::bad_frame, "virtual CAN " + path_ + ": frame with id " + std::to_string(frame.can_id & CAN_EFF_MASK) +
                                                   " has length " + std::to_string(frame.len) + " > 8");
  }
  return frame;
}

}  // namespace tlsbim::dev

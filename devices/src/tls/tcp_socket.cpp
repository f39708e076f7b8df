#include "tlsbim/devices/tls/tcp_socket.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev::tls {
namespace {

using Clock = std::chrono::steady_clock;

std::string endpoint(const std::string& host, std::uint16_t port) { return host + ":" + std::to_string(port); }

Error os_error(const std::string& what) {
  const int e = errno;
  const DeviceErrc kind = (e == ECONNRESET || e == EPIPE || e == ECONNREFUSED || e == ENOTCONN) ? DeviceErrc::disconnected
                                                                                                  : DeviceErrc::io;
  return device_error(kind, what + ": " + std::strerror(e));
}

bool set_nonblocking(int fd) {
  const int flags = ::fcntl(fd, F_GETFL, 0);
  return flags >= 0 && ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) == 0;
}

// Waits for `events` on fd until the deadline: 1 ready, 0 timed out, -1 error.
int wait_fd(int fd, short events, Clock::time_point deadline) {
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left < 0) return 0;
    pollfd p{fd, events, 0};
    const int rc = ::poll(&p, 1, static_cast<int>(left));
    if (rc < 0 && errno == EINTR) continue;
    if (rc <= 0) return rc;
    return 1;
  }
}

}  // namespace

TcpSocket& TcpSocket::operator=(TcpSocket&& other) noexcept {
  if (this != &other) {
    close();
    fd_ = other.release();
  }
  return *this;
}

TcpSocket::~TcpSocket() { close(); }

void TcpSocket::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

int TcpSocket::release() noexcept {
  const int fd = fd_;
  fd_ = -1;
  return fd;
}

void TcpSocket::shutdown() const noexcept {
  if (fd_ >= 0) ::shutdown(fd_, SHUT_RDWR);
}

Result<TcpSocket> TcpSocket::connect(const std::string& host, std::uint16_t port, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const std::string service = std::to_string(port);
  if (const int rc = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &found); rc != 0)
    return device_error(DeviceErrc::not_available, "cannot resolve " + endpoint(host, port) + ": " + ::gai_strerror(rc));
  Error last = device_error(DeviceErrc::not_available, "no address for " + endpoint(host, port));
  for (addrinfo* a = found; a != nullptr; a = a->ai_next) {
    TcpSocket s(::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol));
    if (!s.is_open() || !set_nonblocking(s.fd())) {
      last = os_error("socket for " + endpoint(host, port));
      continue;
    }
    if (::connect(s.fd(), a->ai_addr, a->ai_addrlen) != 0) {
      if (errno != EINPROGRESS) {
        last = os_error("connect to " + endpoint(host, port));
        continue;
      }
      const int ready = wait_fd(s.fd(), POLLOUT, deadline);
      int err = 0;
      socklen_t len = sizeof err;
      if (ready == 0) {
        last = device_error(DeviceErrc::timeout, "connect to " + endpoint(host, port) + " timed out");
        continue;
      }
      if (ready < 0 || ::getsockopt(s.fd(), SOL_SOCKET, SO_ERROR, &err, &len) != 0 || err != 0) {
        errno = err != 0 ? err : errno;
        last = os_error("connect to " + endpoint(host, port));
        continue;
      }
    }
    const int one = 1;
    ::setsockopt(s.fd(), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    ::freeaddrinfo(found);
    return s;
  }
  ::freeaddrinfo(found);
  return last;
}

Result<TcpSocket> TcpSocket::listen(const std::string& host, std::uint16_t port) {
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  if (::inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1)
    return device_error(DeviceErrc::not_available, "listen: " + host + " is not an IPv4 address");
  TcpSocket s(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (!s.is_open()) return os_error("socket for " + endpoint(host, port));
  const int one = 1;
  ::setsockopt(s.fd(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(s.fd(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0)
    return os_error("bind " + endpoint(host, port));
  if (::listen(s.fd(), 16) != 0 || !set_nonblocking(s.fd())) return os_error("listen on " + endpoint(host, port));
  return s;
}

Result<TcpSocket> TcpSocket::accept(std::chrono::milliseconds timeout) const {
  const int ready = wait_fd(fd_, POLLIN, Clock::now() + timeout);
  if (ready == 0) return device_error(DeviceErrc::timeout, "no connection within the timeout");
  if (ready < 0) return os_error("poll on listening socket");
  TcpSocket s(::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK));
  if (!s.is_open()) {
    if (errno == EAGAIN || errno == EWOULDBLOCK) return device_error(DeviceErrc::timeout, "connection went away");
    return os_error("accept");
  }
  const int one = 1;
  ::setsockopt(s.fd(), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return s;
}

Result<std::uint16_t> TcpSocket::local_port() const {
  sockaddr_in addr{};
  socklen_t len = sizeof addr;
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return os_error("getsockname");
  return static_cast<std::uint16_t>(ntohs(addr.sin_port));
}

Status TcpSocket::read_exact(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) const {
  const auto deadline = Clock::now() + timeout;
  std::size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::recv(fd_, out.data() + done, out.size() - done, 0);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n == 0) return device_error(DeviceErrc::disconnected, "peer closed the connection");
    if (errno == EINTR) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK) return os_error("recv");
    const int ready = wait_fd(fd_, POLLIN, deadline);
    if (ready == 0) return device_error(DeviceErrc::timeout, "no data within " + std::to_string(timeout.count()) + " ms");
    if (ready < 0) return os_error("poll");
  }
  return {};
}

Status TcpSocket::write_all(std::span<const std::uint8_t> in, std::chrono::milliseconds timeout) const {
  const auto deadline = Clock::now() + timeout;
  std::size_t done = 0;
  while (done < in.size()) {
    const ssize_t n = ::send(fd_, in.data() + done, in.size() - done, MSG_NOSIGNAL);
    if (n >= 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (errno == EINTR) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK) return os_error("send");
    const int ready = wait_fd(fd_, POLLOUT, deadline);
    if (ready == 0) return device_error(DeviceErrc::timeout, "peer did not read within " + std::to_string(timeout.count()) + " ms");
    if (ready < 0) return os_error("poll");
  }
  return {};
}

}  // namespace tlsbim::dev::tls

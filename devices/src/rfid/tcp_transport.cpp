#include "tlsbim/devices/rfid/tcp_transport.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <thread>

#include "fd_io.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev::rfid {
namespace {

void set_int_option(int fd, int level, int name, int value) { ::setsockopt(fd, level, name, &value, sizeof value); }

bool link_dropped(const Error& e) {
  return e.code == make_error_code(DeviceErrc::disconnected) || e.code == make_error_code(DeviceErrc::io);
}

}  // namespace

std::string TcpTransport::endpoint() const { return "tcp " + config_.host + ":" + std::to_string(config_.port); }

Result<std::unique_ptr<TcpTransport>> TcpTransport::connect(const TcpConfig& config) {
  std::unique_ptr<TcpTransport> t(new TcpTransport(config));
  if (auto st = t->open_socket(); !st) return st.error();
  return t;
}

TcpTransport::~TcpTransport() { close_socket(); }

void TcpTransport::close_socket() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

Status TcpTransport::open_socket() {
  close_socket();
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string port = std::to_string(config_.port);
  if (const int rc = ::getaddrinfo(config_.host.c_str(), port.c_str(), &hints, &found); rc != 0) {
    return device_error(DeviceErrc::not_available, "RFID reader at " + endpoint() + ": cannot resolve host: " + ::gai_strerror(rc));
  }
  Error last = device_error(DeviceErrc::not_available, "RFID reader at " + endpoint() + ": no address to connect to");
  for (addrinfo* ai = found; ai != nullptr; ai = ai->ai_next) {
    const int fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, ai->ai_protocol);
    if (fd < 0) continue;
    int err = ::connect(fd, ai->ai_addr, ai->ai_addrlen) == 0 ? 0 : errno;
    if (err == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      const int r = ::poll(&p, 1, static_cast<int>(config_.connect_timeout.count()));
      if (r == 0) {
        ::close(fd);
        last = device_error(DeviceErrc::timeout, "RFID reader at " + endpoint() + ": no connection within " +
                                                     std::to_string(config_.connect_timeout.count()) + " ms (address, cable, firewall?)");
        continue;
      }
      socklen_t len = sizeof err;
      ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
    }
    if (err != 0) {
      ::close(fd);
      last = device_error(DeviceErrc::not_available, "RFID reader at " + endpoint() + ": connect failed: " + detail::errno_text(err));
      continue;
    }
    set_int_option(fd, IPPROTO_TCP, TCP_NODELAY, 1);
    if (config_.keepalive) {
      set_int_option(fd, SOL_SOCKET, SO_KEEPALIVE, 1);
      set_int_option(fd, IPPROTO_TCP, TCP_KEEPIDLE, config_.keepalive_idle_s);
      set_int_option(fd, IPPROTO_TCP, TCP_KEEPINTVL, config_.keepalive_interval_s);
      set_int_option(fd, IPPROTO_TCP, TCP_KEEPCNT, config_.keepalive_count);
    }
    fd_ = fd;
    ::freeaddrinfo(found);
    return {};
  }
  ::freeaddrinfo(found);
  return last;
}

Status TcpTransport::reconnect() {
  Status st = open_socket();
  for (int attempt = 1; !st && attempt < config_.reconnect_attempts; ++attempt) {
    clock_.sleep_for(config_.reconnect_backoff.delay(attempt));  // between connection attempts, not a race guard
    st = open_socket();
  }
  return st;
}

Result<Bytes> TcpTransport::transact(std::span<const std::uint8_t> request, std::chrono::milliseconds timeout) {
  for (int round = 0;; ++round) {
    if (fd_ < 0) {
      if (auto st = reconnect(); !st) return st.error();
    }
    const auto deadline = detail::Clock::now() + timeout;
    auto result = [&]() -> Result<Bytes> {
      if (auto st = detail::drain_input(fd_, detail::ZeroRead::closed, endpoint()); !st) return st.error();
      if (auto st = detail::write_all(fd_, request, deadline, endpoint()); !st) return st.error();
      return detail::read_frame(fd_, deadline, config_.inter_byte_timeout, detail::ZeroRead::closed, endpoint());
    }();
    if (result.ok() || !link_dropped(result.error())) return result;
    close_socket();
    if (round >= 1) return result;
  }
}

}  // namespace tlsbim::dev::rfid

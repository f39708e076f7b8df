// A TCP socket with a deadline on every wait: connect, listen/accept, read and write exactly
// n bytes. Errors are device errors (timeout, disconnected, io, not_available). Move-only.
#pragma once

#include <chrono>
#include <cstdint>
#include <span>
#include <string>

#include "tlsbim/common/error.hpp"

namespace tlsbim::dev::tls {

class TcpSocket {
 public:
  TcpSocket() = default;
  explicit TcpSocket(int fd) noexcept : fd_(fd) {}
  TcpSocket(TcpSocket&& other) noexcept : fd_(other.release()) {}
  TcpSocket& operator=(TcpSocket&& other) noexcept;
  TcpSocket(const TcpSocket&) = delete;
  TcpSocket& operator=(const TcpSocket&) = delete;
  virtual ~TcpSocket();

  // host is a name or an address; resolves and connects within `timeout`.
  static Result<TcpSocket> connect(const std::string& host, std::uint16_t port, std::chrono::milliseconds timeout);
  // Listens on host:port; port 0 lets the OS pick a free one (see local_port()).
  static Result<TcpSocket> listen(const std::string& host, std::uint16_t port);

  // Waits at most `timeout` for a connection; DeviceErrc::timeout when none came.
  Result<TcpSocket> accept(std::chrono::milliseconds timeout) const;
  Result<std::uint16_t> local_port() const;

  Status read_exact(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) const;
  Status write_all(std::span<const std::uint8_t> in, std::chrono::milliseconds timeout) const;

  // Wakes every thread blocked on this socket (they see a disconnect); the fd stays open.
  void shutdown() const noexcept;
  void close() noexcept;
  int release() noexcept;
  bool is_open() const noexcept { return fd_ >= 0; }
  int fd() const noexcept { return fd_; }

 private:
  int fd_ = -1;
};

}  // namespace tlsbim::dev::tls

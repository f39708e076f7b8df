// ISO-Host advanced frames over TCP (FEIG LAN readers listen on port 10001): connect timeout,
// TCP keepalive, and a reconnect with back-off when the link drops.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "tlsbim/common/backoff.hpp"
#include "tlsbim/common/clock.hpp"
#include "tlsbim/devices/rfid/rfid_transport.hpp"

namespace tlsbim::dev::rfid {

struct TcpConfig {
  std::string host = "127.0.0.1";  // numeric address or host name
  std::uint16_t port = 10001;
  std::chrono::milliseconds connect_timeout{1000};
  std::chrono::milliseconds inter_byte_timeout{50};
  bool keepalive = true;
  int keepalive_idle_s = 5, keepalive_interval_s = 2, keepalive_count = 3;
  int reconnect_attempts = 3;                     // per transact, after the link dropped
  Backoff reconnect_backoff{std::chrono::milliseconds(100), std::chrono::milliseconds(1000)};  // before each further attempt
  Clock* clock = nullptr;  // the back-off's waits (not the socket's own); null: the host's steady clock
};

class TcpTransport final : public RfidTransport {
 public:
  // Connects once; DeviceErrc::not_available (refused, unknown host) or timeout on failure.
  static Result<std::unique_ptr<TcpTransport>> connect(const TcpConfig& config);
  ~TcpTransport() override;
  TcpTransport(const TcpTransport&) = delete;
  TcpTransport& operator=(const TcpTransport&) = delete;

  // Reconnects first when the link is down; resends once on a link dropped mid-request.
  Result<Bytes> transact(std::span<const std::uint8_t> request, std::chrono::milliseconds timeout) override;
  FrameKind frame_kind() const override { return FrameKind::advanced; }
  std::string endpoint() const override;

 private:
  explicit TcpTransport(TcpConfig config) : config_(std::move(config)), clock_(config_.clock ? *config_.clock : steady_) {}
  Status open_socket();
  Status reconnect();
  void close_socket();
  TcpConfig config_;
  SteadyClock steady_;
  Clock& clock_;
  int fd_ = -1;
};

}  // namespace tlsbim::dev::rfid

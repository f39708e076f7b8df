// Driver for a terrestrial laser scanner controlled over Modbus TCP (docs/devices/tls-modbus.md)
// that delivers its points over a separate resumable TCP stream (docs/devices/tls-stream.md).
// Every wait has a timeout; a lost Modbus link is re-established with bounded back-off; a cut
// data stream is resumed from the last good block. Not thread-safe: one caller at a time.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "tlsbim/common/backoff.hpp"
#include "tlsbim/common/clock.hpp"
#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/devices/tls/tls_links.hpp"
#include "tlsbim/devices/tls/tls_types.hpp"

namespace tlsbim::dev::tls {

struct TlsUnitConfig {
  std::chrono::milliseconds connect_timeout{1000};
  std::chrono::milliseconds response_timeout{500};  // one Modbus request/response
  std::chrono::milliseconds stream_timeout{5000};   // one data frame (or the first, while scanning)
  std::chrono::milliseconds poll_interval{10};      // state polling in wait_until_scanned()
  int max_reconnects = 4;                           // Modbus reconnects per request
  Backoff reconnect_backoff{std::chrono::milliseconds(20), std::chrono::milliseconds(500)};  // before each reconnect
  int max_stream_retries = 4;                       // data reconnects without a good block between
  Clock* clock = nullptr;  // status polling and back-off (not the socket's own waits); null: the host's
};

class TlsUnit {
 public:
  // Over links the caller owns (tls_links.hpp), like the robot base over its CAN channel.
  static std::unique_ptr<TlsUnit> over(ModbusLink& modbus, StreamConnector& stream, const TlsUnitConfig& config = {});
  // Over Modbus TCP to host:port and the data stream to the port the unit names; connects.
  static Result<std::unique_ptr<TlsUnit>> connect(const std::string& host, std::uint16_t modbus_port,
                                                  const TlsUnitConfig& config = {});
  virtual ~TlsUnit() = default;

  virtual Result<TlsIdentity> identify() = 0;
  virtual Status set_program(const TlsProgram& program) = 0;
  virtual Result<TlsProgram> program() = 0;
  // Presses the start coil; returns the new scan's id.
  virtual Result<std::uint16_t> start_scan() = 0;
  virtual Status abort() = 0;

  virtual Result<TlsStatus> status() = 0;
  // The compensator's reading of the current (last started) scan; state none without one.
  virtual Result<TlsCompensator> compensator() = 0;
  virtual Result<TlsState> state() = 0;
  virtual Result<double> progress() = 0;  // percent
  // Polls until the unit leaves `scanning`; device_fault when it ends in `error`.
  virtual Result<TlsStatus> wait_until_scanned(std::chrono::milliseconds timeout) = 0;

  // Downloads every point of scan `scan_id` in scanner frame, in the unit's order.
  virtual Result<PointCloud> download(std::uint32_t scan_id) = 0;

  // Counters for operators and tests.
  virtual int modbus_reconnects() const = 0;
  virtual int stream_resumes() const = 0;
};

}  // namespace tlsbim::dev::tls

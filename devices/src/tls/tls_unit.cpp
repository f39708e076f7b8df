#include "tlsbim/devices/tls/tls_unit.hpp"

#include <modbus/modbus.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <thread>
#include <vector>

#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/tls/register_map.hpp"
#include "tlsbim/devices/tls/stream_codec.hpp"
#include "tlsbim/devices/tls/tcp_socket.hpp"

namespace tlsbim::dev::tls {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
// 20 M points (~400 MB of cloud) is more than a full-dome scan at 0.05 deg; beyond that the
// cloud grows block by block as the stream delivers.
constexpr std::size_t kMaxPointsReservedAhead = 20000000;

const char* exception_name(int code) {
  switch (code) {
    case MODBUS_EXCEPTION_ILLEGAL_FUNCTION: return "illegal function";
    case MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS: return "illegal data address";
    case MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE: return "illegal data value";
    case MODBUS_EXCEPTION_SLAVE_OR_SERVER_FAILURE: return "server device failure";
    case MODBUS_EXCEPTION_ACKNOWLEDGE: return "acknowledge";
    case MODBUS_EXCEPTION_SLAVE_OR_SERVER_BUSY: return "server device busy";
    case MODBUS_EXCEPTION_NEGATIVE_ACKNOWLEDGE: return "negative acknowledge";
    case MODBUS_EXCEPTION_MEMORY_PARITY: return "memory parity error";
    case MODBUS_EXCEPTION_GATEWAY_PATH: return "gateway path unavailable";
    case MODBUS_EXCEPTION_GATEWAY_TARGET: return "gateway target failed to respond";
    default: return "unknown exception";
  }
}

// The Modbus exception code carried by a libmodbus errno, or 0 for other failures.
int exception_code(int e) {
  const int code = e - MODBUS_ENOBASE;
  return code >= MODBUS_EXCEPTION_ILLEGAL_FUNCTION && code <= MODBUS_EXCEPTION_GATEWAY_TARGET ? code : 0;
}

DeviceErrc exception_errc(int code) {
  if (code == MODBUS_EXCEPTION_SLAVE_OR_SERVER_BUSY) return DeviceErrc::busy;
  if (code == MODBUS_EXCEPTION_SLAVE_OR_SERVER_FAILURE) return DeviceErrc::device_fault;
  return DeviceErrc::protocol;
}

DeviceErrc link_errc(int e) {
  if (e == ETIMEDOUT) return DeviceErrc::timeout;
  if (e == ECONNRESET || e == EPIPE || e == ECONNREFUSED || e == EBADF || e == ENOTCONN) return DeviceErrc::disconnected;
  if (e >= EMBBADCRC && e <= EMBBADSLAVE) return DeviceErrc::protocol;
  return DeviceErrc::io;
}

std::string range(int first, int count) {
  return std::to_string(first) + ".." + std::to_string(first + count - 1);
}

Error refusal_error(std::uint32_t reason, std::uint32_t scan_id) {
  const std::string scan = "scan " + std::to_string(scan_id);
  switch (static_cast<StreamRefusal>(reason)) {
    case StreamRefusal::unknown_scan:
      return device_error(DeviceErrc::not_available, "TLS data stream: " + scan + " is not held by the unit");
    case StreamRefusal::past_end: return device_error(DeviceErrc::protocol, "TLS data stream: resume block past the end of " + scan);
    case StreamRefusal::aborted: return device_error(DeviceErrc::device_fault, "TLS data stream: " + scan + " was aborted");
    case StreamRefusal::bad_request: return device_error(DeviceErrc::protocol, "TLS data stream: the unit rejected the request");
  }
  return device_error(DeviceErrc::protocol, "TLS data stream: refused with unknown reason " + std::to_string(reason));
}

class ModbusTlsUnit final : public TlsUnit {
 public:
  ModbusTlsUnit(std::string host, std::uint16_t port, const TlsUnitConfig& config)
      : host_(std::move(host)), port_(port), config_(config) {}
  ~ModbusTlsUnit() override { close_link(); }

  Status open_link() {
    close_link();
    const std::string service = std::to_string(port_);
    ctx_ = modbus_new_tcp_pi(host_.c_str(), service.c_str());
    if (ctx_ == nullptr) return device_error(DeviceErrc::io, where() + ": cannot create a Modbus context");
    set_timeout(config_.connect_timeout);
    if (modbus_connect(ctx_) != 0) {
      const int e = errno;
      close_link();
      return device_error(link_errc(e), where() + ": Modbus connect failed: " + modbus_strerror(e));
    }
    set_timeout(config_.response_timeout);
    return {};
  }

  Result<TlsIdentity> identify() override {
    reg::IdentityRegisters r{};
    if (auto st = call("reading identity registers " + range(reg::kVendor, reg::kIdentityCount),
                       [&](modbus_t* c) { return modbus_read_input_registers(c, reg::kVendor, reg::kIdentityCount, r.data()); });
        !st)
      return st.error();
    return reg::decode_identity(r);
  }

  Status set_program(const TlsProgram& program) override {
    if (auto st = reg::validate_program(program); !st) return st;
    const reg::ProgramRegisters r = reg::encode_program(program);
    return call("writing program registers " + range(0, reg::kProgramCount),
                [&](modbus_t* c) { return modbus_write_registers(c, 0, reg::kProgramCount, r.data()); });
  }

  Result<TlsProgram> program() override {
    reg::ProgramRegisters r{};
    if (auto st = call("reading program registers " + range(0, reg::kProgramCount),
                       [&](modbus_t* c) { return modbus_read_registers(c, 0, reg::kProgramCount, r.data()); });
        !st)
      return st.error();
    return reg::decode_program(r);
  }

  Result<std::uint16_t> start_scan() override {
    if (auto st = call("writing the start coil", [&](modbus_t* c) { return modbus_write_bit(c, reg::kStartCoil, 1); }); !st)
      return st.error();
    auto s = status();
    if (!s) return s.error();
    return s->scan_id;
  }

  Status abort() override {
    return call("writing the abort coil", [&](modbus_t* c) { return modbus_write_bit(c, reg::kAbortCoil, 1); });
  }

  Result<TlsStatus> status() override {
    reg::StatusRegisters r{};
    if (auto st = call("reading status registers " + range(reg::kState, reg::kStatusCount),
                       [&](modbus_t* c) { return modbus_read_input_registers(c, reg::kState, reg::kStatusCount, r.data()); });
        !st)
      return st.error();
    return reg::decode_status(r);
  }

  Result<TlsCompensator> compensator() override {
    reg::CompensatorRegisters r{};
    if (auto st = call("reading compensator registers " + range(reg::kCompensator, reg::kCompensatorCount),
                       [&](modbus_t* c) { return modbus_read_input_registers(c, reg::kCompensator, reg::kCompensatorCount, r.data()); });
        !st)
      return st.error();
    return reg::decode_compensator(r);
  }

  Result<TlsState> state() override {
    auto s = status();
    if (!s) return s.error();
    return s->state;
  }

  Result<double> progress() override {
    auto s = status();
    if (!s) return s.error();
    return s->progress_pct;
  }

  Result<TlsStatus> wait_until_scanned(milliseconds timeout) override {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      auto s = status();
      if (!s) return s.error();
      if (s->state != TlsState::scanning) {
        if (s->state == TlsState::error || s->error_code != TlsErrorCode::none)
          return device_error(DeviceErrc::device_fault, where() + ": scan " + std::to_string(s->scan_id) + " ended with " +
                                                            std::string(error_code_name(s->error_code)));
        return s;
      }
      const auto now = Clock::now();
      if (now >= deadline)
        return device_error(DeviceErrc::timeout, where() + ": still scanning (" + std::to_string(s->progress_pct) +
                                                     " %) after " + std::to_string(timeout.count()) + " ms");
      std::this_thread::sleep_for(std::min<Clock::duration>(config_.poll_interval, deadline - now));
    }
  }

  Result<PointCloud> download(std::uint32_t scan_id) override;

  int modbus_reconnects() const override { return reconnects_; }
  int stream_resumes() const override { return resumes_; }

 private:
  std::string where() const { return "TLS unit " + host_ + ":" + std::to_string(port_); }

  void set_timeout(milliseconds t) {
    const auto ms = static_cast<std::uint32_t>(std::max<long long>(t.count(), 1));
    modbus_set_response_timeout(ctx_, ms / 1000, (ms % 1000) * 1000);
  }

  void close_link() {
    if (ctx_ == nullptr) return;
    modbus_close(ctx_);
    modbus_free(ctx_);
    ctx_ = nullptr;
  }

  // Runs one Modbus request; on a link failure reconnects with doubling back-off and
  // retries, at most max_reconnects times. Exception responses are returned at once.
  template <class Op>
  Status call(const std::string& what, Op op) {
    Error last = device_error(DeviceErrc::disconnected, where() + ": not connected");
    for (int attempt = 0; attempt <= config_.max_reconnects; ++attempt) {
      if (attempt > 0) {
        std::this_thread::sleep_for(config_.reconnect_backoff.delay(attempt));
        ++reconnects_;
      }
      if (ctx_ == nullptr) {
        if (auto st = open_link(); !st) {
          last = st.error();
          continue;
        }
      }
      errno = 0;
      if (op(ctx_) != -1) return {};
      const int e = errno;
      if (const int code = exception_code(e); code != 0) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02X", code);
        return device_error(exception_errc(code), where() + ": " + what + ": Modbus exception " + hex + " (" +
                                                      exception_name(code) + ")");
      }
      last = device_error(link_errc(e), where() + ": " + what + ": " + modbus_strerror(e));
      close_link();
    }
    return Error{last.code, last.message + " (after " + std::to_string(config_.max_reconnects) + " reconnects)"};
  }

  std::string host_;
  std::uint16_t port_;
  TlsUnitConfig config_;
  modbus_t* ctx_ = nullptr;
  int reconnects_ = 0;
  int resumes_ = 0;
};

Result<PointCloud> ModbusTlsUnit::download(std::uint32_t scan_id) {
  auto st = status();
  if (!st) return st.error();
  if (st->data_port == 0) return device_error(DeviceErrc::not_available, where() + ": the unit reports no data port");
  PointCloud cloud;
  // The unit's count is a hint, not a promise: reserve at most kMaxPointsReservedAhead and let the
  // cloud grow with what the stream delivers (a corrupt 2^32 - 1 would otherwise ask for ~68 GB).
  if (st->scan_id == scan_id && st->state != TlsState::scanning) cloud.reserve(std::min<std::size_t>(st->point_count, kMaxPointsReservedAhead));
  const std::string stream = "TLS data stream " + host_ + ":" + std::to_string(st->data_port);
  TcpSocket socket;
  std::uint32_t next = 0;
  int failures = 0;
  Error last = device_error(DeviceErrc::disconnected, stream + ": not connected");
  std::vector<std::uint8_t> header(kFrameHeaderSize), body;
  auto fail = [&](const Error& e) {
    last = Error{e.code, stream + ", block " + std::to_string(next) + ": " + e.message};
    ++failures;
    socket.close();
  };
  for (;;) {
    if (!socket.is_open()) {
      if (failures > config_.max_stream_retries)
        return Error{last.code, last.message + " (gave up after " + std::to_string(config_.max_stream_retries) + " resumes)"};
      if (failures > 0) {
        std::this_thread::sleep_for(config_.reconnect_backoff.delay(failures));
        ++resumes_;
      }
      auto connected = TcpSocket::connect(host_, st->data_port, config_.connect_timeout);
      if (!connected) {
        fail(connected.error());
        continue;
      }
      socket = std::move(connected).value();
      const auto request = encode_request({scan_id, next});
      if (auto w = socket.write_all(request, config_.stream_timeout); !w) {
        fail(w.error());
        continue;
      }
    }
    if (auto r = socket.read_exact(header, config_.stream_timeout); !r) {
      fail(r.error());
      continue;
    }
    auto h = decode_frame_header(header);
    if (!h) {
      fail(h.error());
      continue;
    }
    if ((h->flags & kFlagError) != 0) return refusal_error(h->block, scan_id);
    if (h->block != next) {
      fail(device_error(DeviceErrc::bad_frame, "frame numbered " + std::to_string(h->block)));
      continue;
    }
    body.resize(h->body_size());
    if (auto r = socket.read_exact(body, config_.stream_timeout); !r) {
      fail(r.error());
      continue;
    }
    if (auto r = decode_frame_body(*h, header, body, cloud); !r) {
      fail(r.error());
      continue;
    }
    if ((h->flags & kFlagEnd) != 0) break;
    ++next;
    failures = 0;
  }
  auto after = status();
  if (!after) return after.error();
  if (after->scan_id == scan_id && after->point_count != cloud.size())
    return device_error(DeviceErrc::protocol, stream + ": received " + std::to_string(cloud.size()) +
                                                  " points, the unit reports " + std::to_string(after->point_count));
  return cloud;
}

}  // namespace

Result<std::unique_ptr<TlsUnit>> TlsUnit::connect(const std::string& host, std::uint16_t modbus_port,
                                                  const TlsUnitConfig& config) {
  auto unit = std::make_unique<ModbusTlsUnit>(host, modbus_port, config);
  if (auto st = unit->open_link(); !st) return st.error();
  return std::unique_ptr<TlsUnit>(std::move(unit));
}

}  // namespace tlsbim::dev::tls

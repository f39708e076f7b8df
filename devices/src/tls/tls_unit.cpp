#include "tlsbim/devices/tls/tls_unit.hpp"

#include <algorithm>
#include <thread>
#include <vector>

#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/tls/register_map.hpp"
#include "tlsbim/devices/tls/stream_codec.hpp"
#include "tlsbim/devices/tls/tcp_socket.hpp"
#include "tlsbim/devices/tls/tls_links.hpp"

namespace tlsbim::dev::tls {
namespace {

using std::chrono::milliseconds;
// 20 M points (~400 MB of cloud) is more than a full-dome scan at 0.05 deg; beyond that the
// cloud grows block by block as the stream delivers.
constexpr std::size_t kMaxPointsReservedAhead = 20000000;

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

// The unit over its two links, which it holds by reference (owned by the caller, or by
// OwningTlsUnit below).
class ModbusTlsUnit : public TlsUnit {
 public:
  ModbusTlsUnit(ModbusLink& link, StreamConnector& stream, const TlsUnitConfig& config)
      : link_(link), stream_(stream), config_(config), clock_(config.clock ? *config.clock : steady_) {}

  Result<TlsIdentity> identify() override {
    reg::IdentityRegisters r{};
    if (auto st = call([&](ModbusLink& l) { return l.read_input_registers(reg::kVendor, r); }); !st)
      return st.error();
    return reg::decode_identity(r);
  }

  Status set_program(const TlsProgram& program) override {
    if (auto st = reg::validate_program(program); !st) return st;
    const reg::ProgramRegisters r = reg::encode_program(program);
    return call([&](ModbusLink& l) { return l.write_registers(0, r); });
  }

  Result<TlsProgram> program() override {
    reg::ProgramRegisters r{};
    if (auto st = call([&](ModbusLink& l) { return l.read_holding_registers(0, r); }); !st)
      return st.error();
    return reg::decode_program(r);
  }

  Result<std::uint16_t> start_scan() override {
    if (auto st = call([&](ModbusLink& l) { return l.write_coil(reg::kStartCoil, true); }); !st)
      return st.error();
    auto s = status();
    if (!s) return s.error();
    return s->scan_id;
  }

  Status abort() override {
    return call([&](ModbusLink& l) { return l.write_coil(reg::kAbortCoil, true); });
  }

  Result<TlsStatus> status() override {
    reg::StatusRegisters r{};
    if (auto st = call([&](ModbusLink& l) { return l.read_input_registers(reg::kState, r); }); !st)
      return st.error();
    return reg::decode_status(r);
  }

  Result<TlsCompensator> compensator() override {
    reg::CompensatorRegisters r{};
    if (auto st = call([&](ModbusLink& l) { return l.read_input_registers(reg::kCompensator, r); }); !st)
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
    const auto deadline = clock_.now() + timeout;
    for (;;) {
      auto s = status();
      if (!s) return s.error();
      if (s->state != TlsState::scanning) {
        if (s->state == TlsState::error || s->error_code != TlsErrorCode::none)
          return device_error(DeviceErrc::device_fault, where() + ": scan " + std::to_string(s->scan_id) + " ended with " +
                                                            std::string(error_code_name(s->error_code)));
        return s;
      }
      const auto now = clock_.now();
      if (now >= deadline)
        return device_error(DeviceErrc::timeout, where() + ": still scanning (" + std::to_string(s->progress_pct) +
                                                     " %) after " + std::to_string(timeout.count()) + " ms");
      clock_.sleep_for(std::min<Clock::duration>(config_.poll_interval, deadline - now));
    }
  }

  Result<PointCloud> download(std::uint32_t scan_id) override;

  int modbus_reconnects() const override { return reconnects_; }
  int stream_resumes() const override { return resumes_; }

 private:
  std::string where() const { return "TLS unit " + link_.endpoint(); }

  // Runs one Modbus request; on a link failure reconnects with doubling back-off and
  // retries, at most max_reconnects times. Exception responses are returned at once.
  template <class Op>
  Status call(Op op) {
    Error last = device_error(DeviceErrc::disconnected, link_.endpoint() + ": not connected");
    for (int attempt = 0; attempt <= config_.max_reconnects; ++attempt) {
      if (attempt > 0) {
        clock_.sleep_for(config_.reconnect_backoff.delay(attempt));
        ++reconnects_;
      }
      if (!link_.is_open()) {
        if (auto st = link_.open(); !st) {
          last = st.error();
          continue;
        }
      }
      Status done = op(link_);
      if (done) return {};
      if (link_.is_open()) return Error{done.error().code, "TLS unit " + done.error().message};  // an exception response
      last = done.error();
    }
    return Error{last.code, "TLS unit " + last.message + " (after " + std::to_string(config_.max_reconnects) + " reconnects)"};
  }

  ModbusLink& link_;
  StreamConnector& stream_;
  TlsUnitConfig config_;
  SteadyClock steady_;
  Clock& clock_;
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
  const std::string stream = "TLS data stream " + stream_.host() + ":" + std::to_string(st->data_port);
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
        clock_.sleep_for(config_.reconnect_backoff.delay(failures));
        ++resumes_;
      }
      auto connected = stream_.connect(st->data_port, config_.connect_timeout);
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

// A unit that owns its links: they are bases, constructed before the unit and destroyed after.
struct OwnedLinks {
  std::unique_ptr<ModbusLink> modbus;
  std::unique_ptr<StreamConnector> stream;
};

class OwningTlsUnit final : private OwnedLinks, public ModbusTlsUnit {
 public:
  OwningTlsUnit(OwnedLinks links, const TlsUnitConfig& config) : OwnedLinks(std::move(links)), ModbusTlsUnit(*modbus, *stream, config) {}
};

}  // namespace

std::unique_ptr<TlsUnit> TlsUnit::over(ModbusLink& modbus, StreamConnector& stream, const TlsUnitConfig& config) {
  return std::make_unique<ModbusTlsUnit>(modbus, stream, config);
}

Result<std::unique_ptr<TlsUnit>> TlsUnit::connect(const std::string& host, std::uint16_t modbus_port, const TlsUnitConfig& config) {
  OwnedLinks links{modbus_tcp_link(host, modbus_port, config.connect_timeout, config.response_timeout), tcp_stream_connector(host)};
  if (Status st = links.modbus->open(); !st) return Error{st.error().code, "TLS unit " + st.error().message};
  return std::unique_ptr<TlsUnit>(std::make_unique<OwningTlsUnit>(std::move(links), config));
}

}  // namespace tlsbim::dev::tls

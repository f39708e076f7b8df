#include <modbus/modbus.h>

#include <cerrno>
#include <cstdio>

#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/tls/tls_links.hpp"

namespace tlsbim::dev::tls {
namespace {

using std::chrono::milliseconds;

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

std::string range(int first, std::size_t count) { return std::to_string(first) + ".." + std::to_string(first + static_cast<int>(count) - 1); }

class LibmodbusTcpLink final : public ModbusLink {
 public:
  LibmodbusTcpLink(std::string host, std::uint16_t port, milliseconds connect_timeout, milliseconds response_timeout)
      : host_(std::move(host)), port_(port), connect_timeout_(connect_timeout), response_timeout_(response_timeout) {}
  ~LibmodbusTcpLink() override { close(); }

  Status open() override {
    close();
    const std::string service = std::to_string(port_);
    ctx_ = modbus_new_tcp_pi(host_.c_str(), service.c_str());
    if (ctx_ == nullptr) return device_error(DeviceErrc::io, endpoint() + ": cannot create a Modbus context");
    set_timeout(connect_timeout_);
    if (modbus_connect(ctx_) != 0) {
      const int e = errno;
      close();
      return device_error(link_errc(e), endpoint() + ": Modbus connect failed: " + modbus_strerror(e));
    }
    set_timeout(response_timeout_);
    return {};
  }
  bool is_open() const override { return ctx_ != nullptr; }

  Status read_input_registers(int first, std::span<std::uint16_t> out) override {
    return run("reading input registers " + range(first, out.size()),
               [&] { return modbus_read_input_registers(ctx_, first, static_cast<int>(out.size()), out.data()); });
  }
  Status read_holding_registers(int first, std::span<std::uint16_t> out) override {
    return run("reading holding registers " + range(first, out.size()),
               [&] { return modbus_read_registers(ctx_, first, static_cast<int>(out.size()), out.data()); });
  }
  Status write_registers(int first, std::span<const std::uint16_t> values) override {
    return run("writing holding registers " + range(first, values.size()),
               [&] { return modbus_write_registers(ctx_, first, static_cast<int>(values.size()), values.data()); });
  }
  Status write_coil(int address, bool on) override {
    return run("writing coil " + std::to_string(address), [&] { return modbus_write_bit(ctx_, address, on ? 1 : 0); });
  }
  std::string endpoint() const override { return host_ + ":" + std::to_string(port_); }

 private:
  template <class Op>
  Status run(const std::string& what, Op op) {
    if (ctx_ == nullptr) return device_error(DeviceErrc::disconnected, endpoint() + ": " + what + ": not connected");
    errno = 0;
    if (op() != -1) return {};
    const int e = errno;
    if (const int code = exception_code(e); code != 0) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", code);
      return device_error(exception_errc(code), endpoint() + ": " + what + ": Modbus exception " + hex + " (" + exception_name(code) + ")");
    }
    close();  // the link failed: the next request reconnects
    return device_error(link_errc(e), endpoint() + ": " + what + ": " + modbus_strerror(e));
  }

  void set_timeout(milliseconds t) {
    const auto ms = static_cast<std::uint32_t>(std::max<long long>(t.count(), 1));
    modbus_set_response_timeout(ctx_, ms / 1000, (ms % 1000) * 1000);
  }

  void close() {
    if (ctx_ == nullptr) return;
    modbus_close(ctx_);
    modbus_free(ctx_);
    ctx_ = nullptr;
  }

  std::string host_;
  std::uint16_t port_;
  milliseconds connect_timeout_, response_timeout_;
  modbus_t* ctx_ = nullptr;
};

class TcpStreamConnector final : public StreamConnector {
 public:
  explicit TcpStreamConnector(std::string host) : host_(std::move(host)) {}
  Result<TcpSocket> connect(std::uint16_t data_port, milliseconds timeout) override { return TcpSocket::connect(host_, data_port, timeout); }
  std::string host() const override { return host_; }

 private:
  std::string host_;
};

}  // namespace

std::unique_ptr<ModbusLink> modbus_tcp_link(const std::string& host, std::uint16_t port, milliseconds connect_timeout,
                                            milliseconds response_timeout) {
  return std::make_unique<LibmodbusTcpLink>(host, port, connect_timeout, response_timeout);
}

std::unique_ptr<StreamConnector> tcp_stream_connector(const std::string& host) { return std::make_unique<TcpStreamConnector>(host); }

}  // namespace tlsbim::dev::tls

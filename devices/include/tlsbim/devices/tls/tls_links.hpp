// The two links a TLS unit is driven over, taken by reference like the robot's CAN channel
// and the reader's transport (issue 15): a Modbus TCP client (docs/devices/tls-modbus.md) and
// a connector for the point data stream (docs/devices/tls-stream.md). tls_unit.cpp drives a
// unit over any pair; modbus_tcp_link() and tcp_stream_connector() are the real ones.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/devices/tls/tcp_socket.hpp"

namespace tlsbim::dev::tls {

// One Modbus client connection. A request that fails on the link (timeout, reset, a broken
// frame) leaves the link closed, to be opened again; an exception response leaves it open.
// Every error names the endpoint and the request.
class ModbusLink {
 public:
  virtual ~ModbusLink() = default;
  virtual Status open() = 0;  // connects (again)
  virtual bool is_open() const = 0;
  virtual Status read_input_registers(int first, std::span<std::uint16_t> out) = 0;  // FC 04
  virtual Status read_holding_registers(int first, std::span<std::uint16_t> out) = 0;  // FC 03
  virtual Status write_registers(int first, std::span<const std::uint16_t> values) = 0;  // FC 16
  virtual Status write_coil(int address, bool on) = 0;  // FC 05
  virtual std::string endpoint() const = 0;  // "host:port"
};

// Opens a connection to the unit's data port (read from its registers).
class StreamConnector {
 public:
  virtual ~StreamConnector() = default;
  virtual Result<TcpSocket> connect(std::uint16_t data_port, std::chrono::milliseconds timeout) = 0;
  virtual std::string host() const = 0;
};

// libmodbus over TCP; `connect_timeout` for open(), `response_timeout` for each request.
std::unique_ptr<ModbusLink> modbus_tcp_link(const std::string& host, std::uint16_t port, std::chrono::milliseconds connect_timeout,
                                            std::chrono::milliseconds response_timeout);
std::unique_ptr<StreamConnector> tcp_stream_connector(const std::string& host);

}  // namespace tlsbim::dev::tls

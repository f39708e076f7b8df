#include "tlsbim/devices/tls/modbus_request.hpp"

#include "tlsbim/devices/tls/register_map.hpp"

namespace tlsbim::dev::tls::modbus {
namespace {

constexpr std::uint8_t kReadCoils = 0x01;
constexpr std::uint8_t kReadHoldingRegisters = 0x03;
constexpr std::uint8_t kReadInputRegisters = 0x04;
constexpr std::uint8_t kWriteSingleCoil = 0x05;
constexpr std::uint8_t kWriteSingleRegister = 0x06;
constexpr std::uint8_t kWriteMultipleRegisters = 0x10;
constexpr std::size_t kAddressQuantityPdu = 5;   // function, address, quantity (or value)
constexpr std::size_t kWriteMultipleHeader = 6;  // function, address, quantity, byte count
constexpr int kMaxReadBits = 2000;               // §6.1
constexpr int kMaxReadRegisters = 125;           // §6.3, §6.4
constexpr int kMaxWriteRegisters = 123;          // §6.12

int be16(std::span<const std::uint8_t> pdu, std::size_t at) { return (pdu[at] << 8) | pdu[at + 1]; }

// [first, first + count) inside one mapped block of [begin, end).
bool inside(int first, int count, int begin, int end) { return first >= begin && first + count <= end; }

bool input_registers_mapped(int first, int count) {
  return inside(first, count, reg::kVendor, reg::kIdentityCount) || inside(first, count, reg::kState, reg::kInputRegisterCount);
}

}  // namespace

Mbap decode_mbap(std::span<const std::uint8_t, kMbapSize> b) noexcept {
  return {static_cast<std::uint16_t>((b[0] << 8) | b[1]), static_cast<std::uint16_t>((b[2] << 8) | b[3]),
          static_cast<std::uint16_t>((b[4] << 8) | b[5]), b[6]};
}

MbapVerdict check_mbap(const Mbap& header) noexcept {
  if (header.length < 2 || header.length > kMaxPduSize + 1) return MbapVerdict::bad_length;
  if (header.protocol != 0) return MbapVerdict::not_modbus;
  return MbapVerdict::ok;
}

std::optional<std::uint8_t> request_exception(std::span<const std::uint8_t> pdu) noexcept {
  if (pdu.empty()) return kIllegalFunction;
  const std::uint8_t function = pdu[0];
  switch (function) {
    case kReadCoils:
    case kReadHoldingRegisters:
    case kReadInputRegisters: {
      if (pdu.size() != kAddressQuantityPdu) return kIllegalDataValue;
      const int first = be16(pdu, 1), count = be16(pdu, 3);
      const int max = function == kReadCoils ? kMaxReadBits : kMaxReadRegisters;
      if (count < 1 || count > max) return kIllegalDataValue;
      const bool mapped = function == kReadCoils               ? inside(first, count, 0, reg::kCoilCount)
                          : function == kReadHoldingRegisters ? inside(first, count, 0, reg::kProgramCount)
                                                               : input_registers_mapped(first, count);
      return mapped ? std::nullopt : std::optional<std::uint8_t>(kIllegalDataAddress);
    }
    case kWriteSingleCoil: {
      if (pdu.size() != kAddressQuantityPdu) return kIllegalDataValue;
      const int value = be16(pdu, 3);
      if (value != 0x0000 && value != 0xFF00) return kIllegalDataValue;  // §6.5
      return inside(be16(pdu, 1), 1, 0, reg::kCoilCount) ? std::nullopt : std::optional<std::uint8_t>(kIllegalDataAddress);
    }
    case kWriteSingleRegister:
      if (pdu.size() != kAddressQuantityPdu) return kIllegalDataValue;
      return inside(be16(pdu, 1), 1, 0, reg::kProgramCount) ? std::nullopt : std::optional<std::uint8_t>(kIllegalDataAddress);
    case kWriteMultipleRegisters: {
      if (pdu.size() < kWriteMultipleHeader) return kIllegalDataValue;
      const int first = be16(pdu, 1), count = be16(pdu, 3);
      const std::size_t bytes = pdu[5];
      if (count < 1 || count > kMaxWriteRegisters || bytes != 2u * static_cast<std::size_t>(count) ||
          pdu.size() != kWriteMultipleHeader + bytes) {
        return kIllegalDataValue;
      }
      return inside(first, count, 0, reg::kProgramCount) ? std::nullopt : std::optional<std::uint8_t>(kIllegalDataAddress);
    }
    default:
      return kIllegalFunction;  // 0x02, 0x07, 0x08, 0x0B, 0x0F, 0x11, 0x16, 0x17, 0x2B, ... and 0x80-0xFF
  }
}

std::array<std::uint8_t, 2> exception_pdu(std::uint8_t function, std::uint8_t code) noexcept {
  return {static_cast<std::uint8_t>(function | 0x80), code};
}

}  // namespace tlsbim::dev::tls::modbus

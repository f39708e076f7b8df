// The unit's side of Modbus TCP as docs/devices/tls-modbus.md states it, as pure functions over
// bytes: the MBAP header's checks, and which exception (if any) the unit answers to a request
// PDU under its register map. The simulated unit frames and answers with these; a real unit's
// answers can be compared against them. Modbus Application Protocol v1.1b3 §4.1, §6, §7;
// Modbus Messaging on TCP/IP v1.0b §3.1.3.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

namespace tlsbim::dev::tls::modbus {

inline constexpr std::size_t kMbapSize = 7;      // transaction id, protocol id, length, unit id
inline constexpr std::size_t kMaxPduSize = 253;  // §4.1: 256-byte serial ADU less address and CRC
inline constexpr std::uint8_t kIllegalFunction = 0x01;
inline constexpr std::uint8_t kIllegalDataAddress = 0x02;
inline constexpr std::uint8_t kIllegalDataValue = 0x03;

struct Mbap {
  std::uint16_t transaction = 0;
  std::uint16_t protocol = 0;  // 0 = Modbus
  std::uint16_t length = 0;    // bytes that follow: the unit id and the PDU
  std::uint8_t unit = 0;
  std::size_t pdu_size() const { return length - 1u; }
};

enum class MbapVerdict {
  ok,
  not_modbus,  // protocol id != 0: the request is discarded unanswered (Messaging §3.1.3)
  bad_length,  // length outside [2, 254]: the stream cannot be framed any more; close it
};

Mbap decode_mbap(std::span<const std::uint8_t, kMbapSize> bytes) noexcept;
MbapVerdict check_mbap(const Mbap& header) noexcept;

// The exception code the unit answers to `pdu` (function code first), or nullopt when it is
// served. In the spec's order (§6 state diagrams): an unsupported function → 0x01; a quantity,
// value or PDU length out of range → 0x03; an address range outside the map → 0x02.
std::optional<std::uint8_t> request_exception(std::span<const std::uint8_t> pdu) noexcept;

// The exception response PDU: function | 0x80, code (§7). A function code that already has the
// high bit set (0x80-0xFF, reserved for exception responses) is answered with itself.
std::array<std::uint8_t, 2> exception_pdu(std::uint8_t function, std::uint8_t code) noexcept;

}  // namespace tlsbim::dev::tls::modbus

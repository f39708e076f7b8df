// Hexadecimal as the protocol documents print it: numbers "0x0200" (upper case, zero-padded
// to `digits`), byte strings "E28011700000020A" (tag EPCs). The one formatter in the tree.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace tlsbim {

inline std::string hex(std::uint64_t value, int digits) {
  static constexpr char kDigits[] = "0123456789ABCDEF";
  std::string s;
  for (int shift = 4 * (digits - 1); shift >= 0; shift -= 4) s.push_back(kDigits[(value >> shift) & 0x0F]);
  for (std::uint64_t rest = digits >= 16 ? 0 : value >> (4 * digits); rest != 0; rest >>= 4) s.insert(s.begin(), kDigits[rest & 0x0F]);
  return "0x" + s;
}

inline std::string hex_bytes(std::span<const std::uint8_t> bytes) {
  static constexpr char kDigits[] = "0123456789ABCDEF";
  std::string s;
  s.reserve(bytes.size() * 2);
  for (const std::uint8_t b : bytes) {
    s.push_back(kDigits[b >> 4]);
    s.push_back(kDigits[b & 0x0F]);
  }
  return s;
}

}  // namespace tlsbim

// Bytes written the way protocol documents print them: "07 FF B0 01 00 1C 56".
#pragma once

#include <sstream>
#include <string>

#include "tlsbim/devices/rfid/iso_host.hpp"

namespace tlsbim::test {

inline dev::rfid::Bytes hex(const std::string& text) {
  dev::rfid::Bytes out;
  std::istringstream in(text);
  std::string b;
  while (in >> b) out.push_back(static_cast<std::uint8_t>(std::stoul(b, nullptr, 16)));
  return out;
}

}  // namespace tlsbim::test

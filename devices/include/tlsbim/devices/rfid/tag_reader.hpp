// What the scan session needs of an RFID reader (issue 15): the tags in its field now, what
// the reader is, and where it is. The FEIG ISO-Host driver (rfid_reader.hpp) implements it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"

namespace tlsbim::dev::rfid {

// One tag read, the one type from the driver through the session to tags/NNN.json (issue 15).
struct TagRead {
  std::string id;                    // EPC or UID, upper-case hex, MSB first ("tag" in files)
  std::uint8_t tr_type = 0;          // FEIG transponder type code
  std::optional<double> rssi_dbm;    // with antenna records; never a made-up 0 dBm
  int antenna = 0;                   // 0 when the reader does not say
  double time_s = 0.0;               // when it was read: the session's seconds since it started
};

class TagReader {
 public:
  virtual ~TagReader() = default;
  virtual Result<std::vector<TagRead>> inventory() = 0;  // every tag in the field
  virtual Result<std::string> describe() = 0;            // make, model, firmware
  virtual std::string endpoint() const = 0;              // the link, for messages
};

}  // namespace tlsbim::dev::rfid

// The FEIG ISO-Host reader driver: reader info and inventories over an injected transport.
// Broken answers (CRC, truncated, garbage) are retried a bounded number of times; a reader
// that does not answer gives DeviceErrc::timeout. Every error names the reader's endpoint.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/devices/rfid/iso_host_commands.hpp"
#include "tlsbim/devices/rfid/rfid_transport.hpp"
#include "tlsbim/devices/rfid/tag_reader.hpp"

namespace tlsbim::dev::rfid {

struct RfidReaderConfig {
  std::uint8_t address = kBroadcastAddress;
  std::chrono::milliseconds timeout{300};     // per request, until the first answer byte
  int attempts = 3;                           // per command, counting broken answers
  int max_pages = 256;                        // MORE pages in one inventory
  std::optional<std::uint8_t> antenna_mask = 0x01;  // ANT_SEL; set: RSSI and antenna numbers back
};

class RfidReader : public TagReader {
 public:
  explicit RfidReader(RfidTransport& transport, RfidReaderConfig config = {}) : transport_(transport), config_(config) {}
  ~RfidReader() override = default;

  Result<ReaderInfo> reader_info();

  // Every tag in the field, following MORE pages; a broken page restarts the inventory.
  Result<std::vector<TagRead>> inventory() override;
  // "FEIG ISO-Host reader, firmware 3.1, hw type 0x4A" from reader_info().
  Result<std::string> describe() override;
  std::string endpoint() const override { return transport_.endpoint(); }

 private:
  Result<Frame> exchange(const Frame& request);  // one request, one decoded answer
  Result<std::vector<TagRead>> inventory_once();
  Error failed(const std::string& what, int attempts, const Error& last) const;

  RfidTransport& transport_;
  RfidReaderConfig config_;
};

// True for the errors a retry may cure: broken frames and answers to another request.
bool is_retryable(const Error& e);

}  // namespace tlsbim::dev::rfid

// FEIG ISO-Host commands used here: [0x66] Get Reader Info and [0xB0][0x01] ISO-Host
// Inventory with MORE paging, and the status bytes (docs/devices/rfid-iso-host.md).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/devices/rfid/iso_host.hpp"

namespace tlsbim::dev::rfid {

inline constexpr std::uint8_t kCmdReaderInfo = 0x66;
inline constexpr std::uint8_t kCmdIsoHost = 0xB0;
inline constexpr std::uint8_t kIsoInventory = 0x01;
inline constexpr std::uint8_t kModeMore = 0x80;     // inventory MODE bit 7: next page after 0x94
inline constexpr std::uint8_t kModeAntenna = 0x10;  // inventory MODE bit 4: ANT_SEL + antenna records
inline constexpr std::uint8_t kTrTypeIso15693 = 0x03;
inline constexpr std::uint8_t kTrTypeEpcGen2 = 0x84;

namespace status {
inline constexpr std::uint8_t ok = 0x00;
inline constexpr std::uint8_t no_transponder = 0x01;
inline constexpr std::uint8_t data_false = 0x02;       // CRC error on the air interface
inline constexpr std::uint8_t parameter_range = 0x11;
inline constexpr std::uint8_t unknown_command = 0x80;
inline constexpr std::uint8_t length_error = 0x81;     // protocol length error
inline constexpr std::uint8_t command_not_available = 0x82;
inline constexpr std::uint8_t rf_communication_error = 0x83;
inline constexpr std::uint8_t more_data = 0x94;        // more data sets: repeat with kModeMore
inline constexpr std::uint8_t iso_error = 0x95;
}  // namespace status

// "0x94 more data" etc.; unknown codes print as "0x?? unknown status".
std::string status_name(std::uint8_t code);

struct InventoryRequest {
  bool more = false;                         // fetch the next page (after status 0x94)
  std::optional<std::uint8_t> antenna_mask;  // set: ANT bit, ANT_SEL byte, antenna records back
};
Frame make_inventory_request(const InventoryRequest& request, std::uint8_t address, FrameKind kind);

struct AntennaRecord {
  std::uint8_t antenna = 1;
  std::uint8_t rssi = 0;  // -dBm: 65 means -65 dBm
};

struct Transponder {
  std::uint8_t tr_type = kTrTypeEpcGen2;
  std::uint8_t iddt = 0x00;     // identifier data type (0x00: EPC)
  std::uint8_t dsfid = 0x00;    // ISO 15693 layout only
  Bytes id;                     // EPC or UID, MSB first
  std::vector<AntennaRecord> antennas;  // with the ANT bit only
};

struct InventoryPage {
  std::uint8_t status = status::ok;
  std::vector<Transponder> transponders;
};

// Response payload (STATUS, DATA-SETS, data sets) of an inventory made with or without ANT.
Bytes encode_inventory_payload(const InventoryPage& page, bool with_antenna);
Result<InventoryPage> parse_inventory_response(const Frame& frame, bool with_antenna);

struct ReaderInfo {  // [0x66] MODE 0x00: RF controller firmware
  std::uint16_t sw_rev = 0;
  std::uint8_t d_rev = 0, hw_type = 0, sw_type = 0;
  std::uint16_t tr_type = 0, rx_buf = 0, tx_buf = 0;
};
Frame make_reader_info_request(std::uint8_t address, FrameKind kind);
Bytes encode_reader_info_payload(const ReaderInfo& info);  // STATUS 0x00 + 11 bytes
Result<ReaderInfo> parse_reader_info_response(const Frame& frame);

}  // namespace tlsbim::dev::rfid

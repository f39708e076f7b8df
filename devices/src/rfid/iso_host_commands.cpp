#include "tlsbim/devices/rfid/iso_host_commands.hpp"

#include <cstdio>

#include "tlsbim/common/hex.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev::rfid {
namespace {

Error short_payload(const char* what, std::size_t need, std::size_t have) {
  return device_error(DeviceErrc::protocol, std::string("ISO-Host ") + what + " response too short: needs " + std::to_string(need) +
                                                " bytes at least, has " + std::to_string(have));
}

// Reads a payload front to back; every take checks the remaining length.
class Cursor {
 public:
  explicit Cursor(const Bytes& bytes) : bytes_(bytes) {}
  bool has(std::size_t n) const { return pos_ + n <= bytes_.size(); }
  std::uint8_t u8() { return bytes_[pos_++]; }
  std::uint16_t u16() {  // MSB first, as the reader sends data
    const auto hi = u8();
    return static_cast<std::uint16_t>((hi << 8) | u8());
  }
  Bytes take(std::size_t n) {
    Bytes out(bytes_.begin() + static_cast<std::ptrdiff_t>(pos_), bytes_.begin() + static_cast<std::ptrdiff_t>(pos_ + n));
    pos_ += n;
    return out;
  }
  std::size_t pos() const { return pos_; }
  std::size_t size() const { return bytes_.size(); }

 private:
  const Bytes& bytes_;
  std::size_t pos_ = 0;
};

std::string hex8(std::uint8_t v) { return hex(v, 2); }

void put16(Bytes& out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v >> 8));
  out.push_back(static_cast<std::uint8_t>(v & 0xFF));
}

Result<Transponder> parse_data_set(Cursor& c, bool with_antenna, std::size_t index) {
  const auto fail = [&](const char* field) {
    return device_error(DeviceErrc::protocol, "ISO-Host inventory data set " + std::to_string(index) + " cut short in " + field + " at byte " +
                                                  std::to_string(c.pos()) + " of " + std::to_string(c.size()));
  };
  Transponder t;
  if (with_antenna) {
    if (!c.has(1)) return fail("FLAGS");
    c.u8();  // FLAGS: informative only
  }
  if (!c.has(1)) return fail("TR-TYPE");
  t.tr_type = c.u8();
  if (!with_antenna && t.tr_type == kTrTypeIso15693) {
    if (!c.has(9)) return fail("DSFID/UID");
    t.dsfid = c.u8();
    t.id = c.take(8);
    return t;
  }
  if (!c.has(2)) return fail("IDDT/IDD_LEN");
  t.iddt = c.u8();
  const std::size_t len = c.u8();
  if (!c.has(len)) return fail("IDD");
  t.id = c.take(len);
  if (!with_antenna) return t;
  if (!c.has(1)) return fail("ANT_CNT");
  const std::size_t count = c.u8();
  for (std::size_t a = 0; a < count; ++a) {
    if (!c.has(6)) return fail("antenna record");
    AntennaRecord r;
    r.antenna = c.u8();
    r.rssi = c.u8();
    c.take(4);  // reserved
    t.antennas.push_back(r);
  }
  return t;
}

}  // namespace

std::string status_name(std::uint8_t code) {
  const char* name = nullptr;
  switch (code) {
    case status::ok: name = "OK"; break;
    case status::no_transponder: name = "no transponder"; break;
    case status::data_false: name = "data false (CRC error)"; break;
    case 0x03: name = "write error"; break;
    case 0x04: name = "address error"; break;
    case 0x05: name = "wrong transponder type"; break;
    case 0x10: name = "EEPROM failure"; break;
    case status::parameter_range: name = "parameter range error"; break;
    case 0x13: name = "login required"; break;
    case status::unknown_command: name = "unknown command"; break;
    case status::length_error: name = "length error"; break;
    case status::command_not_available: name = "command not available"; break;
    case status::rf_communication_error: name = "RF communication error"; break;
    case 0x84: name = "RF warning"; break;
    case status::more_data: name = "more data"; break;
    case status::iso_error: name = "ISO error"; break;
    default: name = "unknown status"; break;
  }
  char buf[8];
  std::snprintf(buf, sizeof buf, "0x%02X ", static_cast<unsigned>(code));
  return buf + std::string(name);
}

Frame make_inventory_request(const InventoryRequest& request, std::uint8_t address, FrameKind kind) {
  Frame f{kind, address, kCmdIsoHost, {}};
  std::uint8_t mode = request.more ? kModeMore : 0x00;
  if (request.antenna_mask) mode = static_cast<std::uint8_t>(mode | kModeAntenna);
  f.payload = {kIsoInventory, mode};
  if (request.antenna_mask) f.payload.push_back(*request.antenna_mask);
  return f;
}

Bytes encode_inventory_payload(const InventoryPage& page, bool with_antenna) {
  Bytes out{page.status};
  if (page.status != status::ok && page.status != status::more_data) return out;
  out.push_back(static_cast<std::uint8_t>(page.transponders.size()));
  for (const auto& t : page.transponders) {
    if (with_antenna) out.push_back(t.antennas.empty() ? 0x00 : 0x01);  // FLAGS
    out.push_back(t.tr_type);
    if (!with_antenna && t.tr_type == kTrTypeIso15693) {
      out.push_back(t.dsfid);
      Bytes uid = t.id;
      uid.resize(8, 0x00);
      out.insert(out.end(), uid.begin(), uid.end());
      continue;
    }
    out.push_back(t.iddt);
    out.push_back(static_cast<std::uint8_t>(t.id.size()));
    out.insert(out.end(), t.id.begin(), t.id.end());
    if (!with_antenna) continue;
    out.push_back(static_cast<std::uint8_t>(t.antennas.size()));
    for (const auto& a : t.antennas) out.insert(out.end(), {a.antenna, a.rssi, 0x00, 0x00, 0x00, 0x00});
  }
  return out;
}

Result<InventoryPage> parse_inventory_response(const Frame& frame, bool with_antenna) {
  if (frame.command != kCmdIsoHost) {
    return device_error(DeviceErrc::protocol, "ISO-Host inventory answered by command " + hex8(frame.command));
  }
  Cursor c(frame.payload);
  if (!c.has(1)) return short_payload("inventory", 1, 0);
  InventoryPage page;
  page.status = c.u8();
  if (page.status != status::ok && page.status != status::more_data) return page;
  if (!c.has(1)) return short_payload("inventory", 2, frame.payload.size());
  const std::size_t sets = c.u8();
  for (std::size_t i = 0; i < sets; ++i) {
    auto t = parse_data_set(c, with_antenna, i);
    if (!t) return std::move(t).error();
    page.transponders.push_back(std::move(*t));
  }
  if (c.pos() != c.size()) {
    return device_error(DeviceErrc::protocol, "ISO-Host inventory response has " + std::to_string(c.size() - c.pos()) +
                                                  " bytes after its " + std::to_string(sets) + " data sets");
  }
  return page;
}

Frame make_reader_info_request(std::uint8_t address, FrameKind kind) { return Frame{kind, address, kCmdReaderInfo, {0x00}}; }

Bytes encode_reader_info_payload(const ReaderInfo& info) {
  Bytes out{status::ok};
  put16(out, info.sw_rev);
  out.insert(out.end(), {info.d_rev, info.hw_type, info.sw_type});
  put16(out, info.tr_type);
  put16(out, info.rx_buf);
  put16(out, info.tx_buf);
  return out;
}

Result<ReaderInfo> parse_reader_info_response(const Frame& frame) {
  if (frame.command != kCmdReaderInfo) {
    return device_error(DeviceErrc::protocol, "ISO-Host reader info answered by command " + hex8(frame.command));
  }
  Cursor c(frame.payload);
  if (!c.has(1)) return short_payload("reader info", 1, 0);
  const std::uint8_t st = c.u8();
  if (st != status::ok) return device_error(DeviceErrc::device_fault, "ISO-Host reader info refused: status " + status_name(st));
  if (!c.has(11)) return short_payload("reader info", 12, frame.payload.size());
  ReaderInfo info;
  info.sw_rev = c.u16();
  info.d_rev = c.u8();
  info.hw_type = c.u8();
  info.sw_type = c.u8();
  info.tr_type = c.u16();
  info.rx_buf = c.u16();
  info.tx_buf = c.u16();
  return info;
}

}  // namespace tlsbim::dev::rfid

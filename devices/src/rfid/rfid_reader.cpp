#include "tlsbim/devices/rfid/rfid_reader.hpp"

#include <algorithm>
#include <cstdio>
#include <set>

#include "tlsbim/common/hex.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev::rfid {
namespace {

std::string hex8(std::uint8_t v) { return hex(v, 2); }

std::string to_hex(const Bytes& bytes) { return hex_bytes(bytes); }

}  // namespace

bool is_retryable(const Error& e) {
  return e.code == make_error_code(DeviceErrc::bad_frame) || e.code == make_error_code(DeviceErrc::protocol);
}

Error RfidReader::failed(const std::string& what, int attempts, const Error& last) const {
  const std::string who = "RFID reader at " + transport_.endpoint();
  std::string reason = last.message;
  if (reason.rfind(who, 0) == 0) {  // the transport named the reader already
    reason.erase(0, who.size());
    reason.erase(0, reason.find_first_not_of(": "));
  }
  return {last.code, who + ": " + what + " failed after " + std::to_string(attempts) + (attempts == 1 ? " attempt: " : " attempts: ") + reason};
}

Result<Frame> RfidReader::exchange(const Frame& request) {
  auto bytes = encode_frame(request);
  if (!bytes) return std::move(bytes).error();
  auto answer = transport_.transact(*bytes, config_.timeout);
  if (!answer) return std::move(answer).error();
  auto frame = decode_frame(*answer);
  if (!frame) return std::move(frame).error();
  if (frame->command != request.command) {
    return device_error(DeviceErrc::protocol, "answer to command " + hex8(frame->command) + " instead of " + hex8(request.command));
  }
  if (request.address != kBroadcastAddress && frame->address != request.address) {
    return device_error(DeviceErrc::protocol, "answer from bus address " + hex8(frame->address) + " instead of " + hex8(request.address));
  }
  return frame;
}

Result<ReaderInfo> RfidReader::reader_info() {
  const Frame request = make_reader_info_request(config_.address, transport_.frame_kind());
  const int attempts = std::max(1, config_.attempts);
  Error last;
  for (int i = 1; i <= attempts; ++i) {
    auto frame = exchange(request);
    auto info = frame ? parse_reader_info_response(*frame) : Result<ReaderInfo>(std::move(frame).error());
    if (info) return info;
    last = std::move(info).error();
    if (!is_retryable(last)) return failed("reader info", i, last);
  }
  return failed("reader info", attempts, last);
}

Result<std::string> RfidReader::describe() {
  auto info = reader_info();
  if (!info) return std::move(info).error();
  char buf[96];
  std::snprintf(buf, sizeof buf, "FEIG ISO-Host reader, firmware %u.%u, hw type 0x%02X", info->sw_rev >> 8, info->sw_rev & 0xFF,
                info->hw_type);
  return std::string(buf);
}

Result<std::vector<TagRead>> RfidReader::inventory_once() {
  std::vector<TagRead> tags;
  std::set<std::string> seen;
  const bool with_antenna = config_.antenna_mask.has_value();
  for (int page = 0; page < config_.max_pages; ++page) {
    const Frame request = make_inventory_request({page > 0, config_.antenna_mask}, config_.address, transport_.frame_kind());
    auto frame = exchange(request);
    if (!frame) return std::move(frame).error();
    auto parsed = parse_inventory_response(*frame, with_antenna);
    if (!parsed) return std::move(parsed).error();
    const std::uint8_t st = parsed->status;
    if (st == status::no_transponder) return tags;
    if (st != status::ok && st != status::more_data) {
      return device_error(DeviceErrc::device_fault, "inventory refused: status " + status_name(st));
    }
    for (const auto& t : parsed->transponders) {
      TagRead r;
      r.id = to_hex(t.id);
      r.tr_type = t.tr_type;
      if (!t.antennas.empty()) {
        const auto best = std::min_element(t.antennas.begin(), t.antennas.end(), [](auto& a, auto& b) { return a.rssi < b.rssi; });
        r.rssi_dbm = -static_cast<double>(best->rssi);
        r.antenna = best->antenna;
      }
      if (seen.insert(r.id).second) tags.push_back(std::move(r));
    }
    if (st == status::ok) return tags;
  }
  return device_error(DeviceErrc::protocol, "inventory still says 'more data' after " + std::to_string(config_.max_pages) + " pages");
}

Result<std::vector<TagRead>> RfidReader::inventory() {
  const int attempts = std::max(1, config_.attempts);
  Error last;
  for (int i = 1; i <= attempts; ++i) {
    auto tags = inventory_once();
    if (tags) return tags;
    last = std::move(tags).error();
    if (!is_retryable(last)) return failed("inventory", i, last);
  }
  return failed("inventory", attempts, last);
}

}  // namespace tlsbim::dev::rfid

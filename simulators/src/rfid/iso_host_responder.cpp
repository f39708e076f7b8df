#include "tlsbim/simulators/rfid/iso_host_responder.hpp"

#include <algorithm>
#include <span>

namespace tlsbim::sim {

namespace rfid = dev::rfid;

std::vector<rfid::Bytes> IsoHostResponder::serve(rfid::Bytes& in) {
  std::vector<rfid::Bytes> answers;
  while (!in.empty()) {
    const auto declared = rfid::declared_frame_size(in);
    if (!declared) break;  // advanced header incomplete
    const bool advanced = in[0] == rfid::kStx;
    if (*declared < (advanced ? rfid::kMinAdvancedFrame : rfid::kMinStandardFrame)) {
      in.clear();  // not a frame start: a real reader stays silent and resynchronises
      break;
    }
    if (in.size() < *declared) break;
    auto request = rfid::decode_frame(std::span<const std::uint8_t>(in).first(*declared));
    in.erase(in.begin(), in.begin() + static_cast<std::ptrdiff_t>(*declared));
    if (!request) continue;  // broken request: no answer (ISO-Host: no reply on a frame failure)
    if (request->address != rfid::kBroadcastAddress && request->address != address_) continue;
    const rfid::Frame reply{request->kind, address_, request->command, answer(*request)};
    if (auto encoded = rfid::encode_frame(reply)) answers.push_back(std::move(encoded).value());
  }
  return answers;
}

rfid::Bytes IsoHostResponder::answer(const rfid::Frame& request) {
  const auto& p = request.payload;
  if (request.command == rfid::kCmdReaderInfo) {
    if (p.size() != 1) return {rfid::status::length_error};
    if (p[0] != 0x00) return {rfid::status::parameter_range};
    return rfid::encode_reader_info_payload(info_);
  }
  if (request.command == rfid::kCmdIsoHost) {
    if (p.empty()) return {rfid::status::length_error};
    if (p[0] == rfid::kIsoInventory) return inventory(request);
    return {rfid::status::command_not_available};
  }
  return {rfid::status::unknown_command};
}

rfid::Bytes IsoHostResponder::inventory(const rfid::Frame& request) {
  const auto& p = request.payload;
  if (p.size() < 2) return {rfid::status::length_error};
  const std::uint8_t mode = p[1];
  const bool with_antenna = (mode & rfid::kModeAntenna) != 0;
  if (p.size() != (with_antenna ? 3u : 2u)) return {rfid::status::length_error};
  if ((mode & rfid::kModeMore) == 0) {
    pending_.clear();
    for (auto& t : read_field_()) pending_.push_back(std::move(t));
  }
  rfid::InventoryPage page;
  if (pending_.empty()) return {rfid::status::no_transponder};
  const std::size_t limit = request.kind == rfid::FrameKind::standard ? rfid::kMaxStandardFrame : rfid::kMaxAdvancedFrame;
  while (!pending_.empty() && page.transponders.size() < std::max<std::size_t>(1, page_size_)) {
    page.transponders.push_back(pending_.front());
    if (page.transponders.size() > 1 && rfid::kMinAdvancedFrame + rfid::encode_inventory_payload(page, with_antenna).size() > limit) {
      page.transponders.pop_back();
      break;
    }
    pending_.pop_front();
  }
  page.status = pending_.empty() ? rfid::status::ok : rfid::status::more_data;
  return rfid::encode_inventory_payload(page, with_antenna);
}

}  // namespace tlsbim::sim

// libFuzzer target for the TLS data-stream codec: any bytes must decode to a request, a
// frame or an error; a frame that passes its CRC must leave a consistent cloud.
// Built only with Clang and -DTLSBIM_BUILD_FUZZERS=ON.
#include <cstddef>
#include <cstdint>
#include <span>

#include "tlsbim/devices/tls/stream_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace tls = tlsbim::dev::tls;
  const std::span<const std::uint8_t> bytes(data, size);
  (void)tls::decode_request(bytes.first(std::min<std::size_t>(size, 12)));
  if (size < 16) return 0;
  auto header = tls::decode_frame_header(bytes.first(16));
  if (!header.ok()) return 0;
  tlsbim::PointCloud cloud;
  const auto body = bytes.subspan(16);
  if (body.size() < header->body_size()) return 0;
  if (tls::decode_frame_body(*header, bytes.first(16), body.first(header->body_size()), cloud).ok()) {
    if (!tlsbim::is_consistent(cloud) || cloud.size() != header->point_count) __builtin_trap();
  }
  return 0;
}

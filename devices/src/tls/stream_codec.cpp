#include "tlsbim/devices/tls/stream_codec.hpp"

#include <array>
#include <bit>
#include <cstring>
#include <string>

#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev::tls {
namespace {

// Slice-by-4 tables for the reflected polynomial 0xEDB88320.
constexpr std::array<std::array<std::uint32_t, 256>, 4> make_crc_tables() {
  std::array<std::array<std::uint32_t, 256>, 4> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
    t[0][i] = c;
  }
  for (std::uint32_t i = 0; i < 256; ++i) {
    for (std::size_t s = 1; s < 4; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFFu];
  }
  return t;
}
constexpr auto kCrcTables = make_crc_tables();

void put_u32(std::uint8_t* out, std::uint32_t v) noexcept {
  out[0] = static_cast<std::uint8_t>(v);
  out[1] = static_cast<std::uint8_t>(v >> 8);
  out[2] = static_cast<std::uint8_t>(v >> 16);
  out[3] = static_cast<std::uint8_t>(v >> 24);
}

std::uint32_t get_u32(const std::uint8_t* in) noexcept {
  return static_cast<std::uint32_t>(in[0]) | (static_cast<std::uint32_t>(in[1]) << 8) |
         (static_cast<std::uint32_t>(in[2]) << 16) | (static_cast<std::uint32_t>(in[3]) << 24);
}

void put_header(std::uint8_t* out, std::uint32_t block, std::uint32_t count, std::uint32_t flags) noexcept {
  put_u32(out, kFrameMagic);
  put_u32(out + 4, block);
  put_u32(out + 8, count);
  put_u32(out + 12, flags);
}

Error bad_frame(const std::string& what) { return device_error(DeviceErrc::bad_frame, "TLS data stream: " + what); }

}  // namespace

std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t previous) noexcept {
  std::uint32_t c = ~previous;
  const std::uint8_t* p = bytes.data();
  std::size_t n = bytes.size();
  for (; n >= 4; n -= 4, p += 4) {
    c ^= get_u32(p);
    c = kCrcTables[3][c & 0xFFu] ^ kCrcTables[2][(c >> 8) & 0xFFu] ^ kCrcTables[1][(c >> 16) & 0xFFu] ^
        kCrcTables[0][c >> 24];
  }
  for (; n > 0; --n, ++p) c = (c >> 8) ^ kCrcTables[0][(c ^ *p) & 0xFFu];
  return ~c;
}

std::vector<std::uint8_t> encode_request(const StreamRequest& request) {
  std::vector<std::uint8_t> out(kRequestSize);
  put_u32(out.data(), kRequestMagic);
  put_u32(out.data() + 4, request.scan_id);
  put_u32(out.data() + 8, request.first_block);
  return out;
}

Result<StreamRequest> decode_request(std::span<const std::uint8_t> bytes) {
  if (bytes.size() != kRequestSize)
    return bad_frame("request of " + std::to_string(bytes.size()) + " bytes, expected 12");
  if (get_u32(bytes.data()) != kRequestMagic) return bad_frame("request does not start with \"TLSR\"");
  return StreamRequest{get_u32(bytes.data() + 4), get_u32(bytes.data() + 8)};
}

void encode_frame(std::uint32_t block, std::uint32_t flags, const PointCloud& cloud, std::size_t first,
                  std::size_t count, std::vector<std::uint8_t>& out) {
  const std::size_t start = out.size();
  out.resize(start + kFrameHeaderSize + count * kPointSize + kCrcSize);
  std::uint8_t* p = out.data() + start;
  put_header(p, block, static_cast<std::uint32_t>(count), flags);
  std::uint8_t* q = p + kFrameHeaderSize;
  for (std::size_t i = first; i < first + count; ++i, q += kPointSize) {
    const Eigen::Vector3f& v = cloud.points[i];
    put_u32(q, std::bit_cast<std::uint32_t>(v.x()));
    put_u32(q + 4, std::bit_cast<std::uint32_t>(v.y()));
    put_u32(q + 8, std::bit_cast<std::uint32_t>(v.z()));
    put_u32(q + 12, std::bit_cast<std::uint32_t>(cloud.intensity[i]));
  }
  put_u32(q, crc32(std::span<const std::uint8_t>(p, static_cast<std::size_t>(q - p))));
}

void encode_empty_frame(std::uint32_t block, std::uint32_t flags, std::vector<std::uint8_t>& out) {
  encode_frame(block, flags, PointCloud{}, 0, 0, out);
}

Result<FrameHeader> decode_frame_header(std::span<const std::uint8_t> header) {
  if (header.size() != kFrameHeaderSize)
    return bad_frame("frame header of " + std::to_string(header.size()) + " bytes, expected 16");
  if (get_u32(header.data()) != kFrameMagic) return bad_frame("frame does not start with \"TLSB\" (garbage on the stream?)");
  FrameHeader h{get_u32(header.data() + 4), get_u32(header.data() + 8), get_u32(header.data() + 12)};
  if (h.point_count > kMaxPointsPerFrame)
    return bad_frame("frame " + std::to_string(h.block) + " claims " + std::to_string(h.point_count) +
                     " points, more than the limit of 65536");
  if ((h.flags & (kFlagEnd | kFlagError)) != 0 && h.point_count != 0)
    return bad_frame("end or refusal frame " + std::to_string(h.block) + " carries points");
  return h;
}

Status decode_frame_body(const FrameHeader& header, std::span<const std::uint8_t> header_bytes,
                         std::span<const std::uint8_t> body, PointCloud& cloud) {
  if (header_bytes.size() != kFrameHeaderSize || body.size() != header.body_size())
    return bad_frame("frame " + std::to_string(header.block) + " has the wrong length");
  const std::size_t payload = body.size() - kCrcSize;
  const std::uint32_t crc = crc32(body.first(payload), crc32(header_bytes));
  const std::uint32_t sent = get_u32(body.data() + payload);
  if (crc != sent) return bad_frame("CRC32 mismatch in frame " + std::to_string(header.block));
  const std::size_t n = header.point_count;
  const std::uint8_t* q = body.data();
  for (std::size_t i = 0; i < n; ++i, q += kPointSize) {
    cloud.points.emplace_back(std::bit_cast<float>(get_u32(q)), std::bit_cast<float>(get_u32(q + 4)),
                              std::bit_cast<float>(get_u32(q + 8)));
    cloud.intensity.push_back(std::bit_cast<float>(get_u32(q + 12)));
  }
  return {};
}

}  // namespace tlsbim::dev::tls

// The TLS data stream's wire format (docs/devices/tls-stream.md), pure: the client's request
// (magic, scan id, first block) and the server's frames (magic, block number, point count,
// flags, x y z intensity float32 LE per point, CRC32). No I/O here.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"

namespace tlsbim::dev::tls {

inline constexpr std::uint32_t kRequestMagic = 0x52534C54;  // bytes "TLSR"
inline constexpr std::uint32_t kFrameMagic = 0x42534C54;    // bytes "TLSB"
inline constexpr std::size_t kRequestSize = 12;
inline constexpr std::size_t kFrameHeaderSize = 16;
inline constexpr std::size_t kPointSize = 16;
inline constexpr std::size_t kCrcSize = 4;
inline constexpr std::uint32_t kMaxPointsPerFrame = 65536;

// Frame flags.
inline constexpr std::uint32_t kFlagEnd = 1;    // end of scan: block number = data block count
inline constexpr std::uint32_t kFlagError = 2;  // refused: block number = StreamRefusal

enum class StreamRefusal : std::uint32_t { unknown_scan = 1, past_end = 2, aborted = 3, bad_request = 4 };

struct StreamRequest {
  std::uint32_t scan_id = 0;
  std::uint32_t first_block = 0;
};

struct FrameHeader {
  std::uint32_t block = 0;
  std::uint32_t point_count = 0;
  std::uint32_t flags = 0;
  // Bytes that follow the header: payload and CRC.
  std::size_t body_size() const noexcept { return point_count * kPointSize + kCrcSize; }
};

// CRC-32 of zlib/PNG/Ethernet (reflected polynomial 0xEDB88320, preset and final xor
// 0xFFFFFFFF); pass the previous value to continue a running CRC.
std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t previous = 0) noexcept;

std::vector<std::uint8_t> encode_request(const StreamRequest& request);
Result<StreamRequest> decode_request(std::span<const std::uint8_t> bytes);  // exactly 12 bytes

// Appends one frame carrying cloud's points [first, first + count) to `out`.
void encode_frame(std::uint32_t block, std::uint32_t flags, const PointCloud& cloud, std::size_t first,
                  std::size_t count, std::vector<std::uint8_t>& out);
// Appends a frame without points (end or refusal).
void encode_empty_frame(std::uint32_t block, std::uint32_t flags, std::vector<std::uint8_t>& out);

// Reads the 16 header bytes: magic, and a point count no larger than kMaxPointsPerFrame.
Result<FrameHeader> decode_frame_header(std::span<const std::uint8_t> header);
// Checks the CRC over header + body and appends the body's points to `cloud`; on any error
// `cloud` is left as it was.
Status decode_frame_body(const FrameHeader& header, std::span<const std::uint8_t> header_bytes,
                         std::span<const std::uint8_t> body, PointCloud& cloud);

}  // namespace tlsbim::dev::tls

// The E57 physical layer (ASTM E2807 sections 7-9): pages with their CRC-32C, the file
// header, the binary section and packet headers, and the bit-packed integer codec. Internal
// to common/ (e57_reader.cpp, e57_writer.cpp).
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"

namespace tlsbim::e57 {

inline constexpr std::uint64_t kPageSize = 1024;           // physical page
inline constexpr std::uint64_t kPageData = kPageSize - 4;  // logical bytes per page; the CRC follows
inline constexpr std::size_t kFileHeaderSize = 48;         // signature, versions, 4 x uint64
inline constexpr std::size_t kSectionHeaderSize = 32;      // id, 7 reserved, 3 x uint64
inline constexpr std::size_t kDataPacketHeaderSize = 6;    // type, flags, length - 1, stream count
inline constexpr std::size_t kMaxPacketSize = 65536;
inline constexpr std::uint8_t kCompressedVectorSection = 1;
inline constexpr std::uint8_t kIndexPacket = 0, kDataPacket = 1, kEmptyPacket = 2;
inline constexpr char kSignature[8] = {'A', 'S', 'T', 'M', '-', 'E', '5', '7'};

inline std::uint64_t logical_of(std::uint64_t physical) { return physical / kPageSize * kPageData + physical % kPageSize; }
inline std::uint64_t physical_of(std::uint64_t logical) { return logical / kPageData * kPageSize + logical % kPageData; }
inline bool is_data_byte(std::uint64_t physical) { return physical % kPageSize < kPageData; }

inline std::uint64_t le_u64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline std::uint32_t le_u32(const std::uint8_t* p) { return static_cast<std::uint32_t>(p[0] | (p[1] << 8) | (p[2] << 16)) | (static_cast<std::uint32_t>(p[3]) << 24); }
inline std::uint16_t le_u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
inline void put_le(std::uint8_t* p, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// Reads the logical byte stream of a file, checking each page's CRC when it is first read.
class PagedReader {
 public:
  static Result<PagedReader> open(const std::filesystem::path& path);
  PagedReader(PagedReader&& o) noexcept;
  PagedReader& operator=(PagedReader&&) = delete;
  ~PagedReader();

  std::uint64_t physical_length() const { return physical_length_; }
  std::uint64_t logical_length() const { return physical_length_ / kPageSize * kPageData; }
  // Copies `size` logical bytes from `logical` on; an error names the page that failed.
  Status read(std::uint64_t logical, std::uint8_t* out, std::size_t size);

 private:
  static constexpr std::uint64_t kBlockPages = 256;  // read and checked together: 256 KiB
  PagedReader(std::filesystem::path path, int fd, std::uint64_t length) : path_(std::move(path)), fd_(fd), physical_length_(length) {}
  // The data of `page`, its block read and every page of it checked.
  Result<const std::uint8_t*> page_data(std::uint64_t page);
  std::filesystem::path path_;
  int fd_ = -1;
  std::uint64_t physical_length_ = 0;
  std::vector<std::uint8_t> block_;
  std::uint64_t block_first_ = UINT64_MAX, block_pages_ = 0;
};

// Writes a logical byte stream as checksummed pages to a file; page 0 is kept until
// finish() so that the file header, written last, lands in it.
class PagedWriter {
 public:
  PagedWriter(std::FILE* file, std::string name) : file_(file), name_(std::move(name)) {}
  std::uint64_t logical_position() const { return position_; }
  Status write(const std::uint8_t* data, std::size_t size);
  Status pad_to(std::uint64_t alignment);  // zero bytes up to a multiple of `alignment`
  // Completes the last page, then writes page 0 with `header` at its start.
  Status finish(const std::array<std::uint8_t, kFileHeaderSize>& header, std::uint64_t& physical_length);

 private:
  Status flush_page();
  std::FILE* file_;
  std::string name_;
  std::array<std::uint8_t, kPageSize> page_{};
  std::array<std::uint8_t, kPageSize> first_page_{};
  std::uint64_t position_ = 0;  // logical bytes written
};

// Bits a bit-packed integer in [minimum, maximum] takes: ceil(log2(maximum - minimum + 1)).
int bits_for_range(std::int64_t minimum, std::int64_t maximum);

}  // namespace tlsbim::e57

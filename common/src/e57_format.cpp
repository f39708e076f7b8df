#include "e57_format.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "tlsbim/common/hex.hpp"
#include "tlsbim/common/e57_io.hpp"

namespace tlsbim {
namespace {

// Slicing-by-8 tables for the reflected Castagnoli polynomial 0x82F63B78.
struct Crc32cTables {
  std::uint32_t t[8][256];
  Crc32cTables() {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ ((c & 1u) ? 0x82F63B78u : 0u);
      t[0][i] = c;
    }
    for (std::uint32_t i = 0; i < 256; ++i) {
      for (int s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFFu];
    }
  }
};

const Crc32cTables& crc_tables() {
  static const Crc32cTables tables;
  return tables;
}

}  // namespace

std::uint32_t crc32c(const std::uint8_t* data, std::size_t size) noexcept {
  const auto& t = crc_tables().t;
  std::uint32_t c = 0xFFFFFFFFu;
  while (size >= 8) {
    const std::uint32_t lo = c ^ (static_cast<std::uint32_t>(data[0]) | static_cast<std::uint32_t>(data[1]) << 8 |
                                  static_cast<std::uint32_t>(data[2]) << 16 | static_cast<std::uint32_t>(data[3]) << 24);
    c = t[7][lo & 0xFFu] ^ t[6][(lo >> 8) & 0xFFu] ^ t[5][(lo >> 16) & 0xFFu] ^ t[4][lo >> 24] ^ t[3][data[4]] ^ t[2][data[5]] ^
        t[1][data[6]] ^ t[0][data[7]];
    data += 8;
    size -= 8;
  }
  while (size-- > 0) c = (c >> 8) ^ t[0][(c ^ *data++) & 0xFFu];
  return c ^ 0xFFFFFFFFu;
}

namespace e57 {
namespace {

// The CRC is stored most significant byte first (as libE57Format and the e57 crate do).
void put_crc(std::uint8_t* page) {
  const std::uint32_t c = crc32c(page, kPageData);
  page[kPageData + 0] = static_cast<std::uint8_t>(c >> 24);
  page[kPageData + 1] = static_cast<std::uint8_t>(c >> 16);
  page[kPageData + 2] = static_cast<std::uint8_t>(c >> 8);
  page[kPageData + 3] = static_cast<std::uint8_t>(c);
}

std::string hex32(std::uint32_t v) { return hex(v, 8); }

}  // namespace

Result<PagedReader> PagedReader::open(const std::filesystem::path& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return make_error(Errc::not_found, path.string() + ": cannot open (" + ec.message() + ")");
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return make_error(Errc::io_error, path.string() + ": cannot open for reading");
  return PagedReader(path, fd, static_cast<std::uint64_t>(size));
}

PagedReader::PagedReader(PagedReader&& o) noexcept
    : path_(std::move(o.path_)), fd_(o.fd_), physical_length_(o.physical_length_), block_(std::move(o.block_)), block_first_(o.block_first_),
      block_pages_(o.block_pages_) {
  o.fd_ = -1;
}

PagedReader::~PagedReader() {
  if (fd_ >= 0) ::close(fd_);
}

Result<const std::uint8_t*> PagedReader::page_data(std::uint64_t page) {
  if (page >= block_first_ && page < block_first_ + block_pages_) return block_.data() + (page - block_first_) * kPageSize;
  const std::uint64_t at = page * kPageSize;
  if (at + kPageSize > physical_length_) {
    return make_error(Errc::invalid_data, path_.string() + ": page " + std::to_string(page) + " lies beyond the end of the file (" +
                                              std::to_string(physical_length_) + " bytes): truncated");
  }
  const std::uint64_t pages = std::min(kBlockPages, (physical_length_ - at) / kPageSize);
  block_.resize(static_cast<std::size_t>(pages * kPageSize));
  block_first_ = UINT64_MAX;
  std::size_t got = 0;
  while (got < block_.size()) {
    const ssize_t n = ::pread(fd_, block_.data() + got, block_.size() - got, static_cast<off_t>(at + got));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return make_error(Errc::io_error, path_.string() + ": cannot read page " + std::to_string(page + got / kPageSize));
    got += static_cast<std::size_t>(n);
  }
  for (std::uint64_t k = 0; k < pages; ++k) {
    const std::uint8_t* p = block_.data() + k * kPageSize;
    const std::uint32_t stored = static_cast<std::uint32_t>(p[kPageData]) << 24 | static_cast<std::uint32_t>(p[kPageData + 1]) << 16 |
                                 static_cast<std::uint32_t>(p[kPageData + 2]) << 8 | p[kPageData + 3];
    const std::uint32_t computed = crc32c(p, kPageData);
    if (stored != computed) {
      const std::uint64_t bad = page + k, from = bad * kPageSize;
      return make_error(Errc::invalid_data, path_.string() + ": page " + std::to_string(bad) + " (bytes " + std::to_string(from) + "-" +
                                                std::to_string(from + kPageSize - 1) + ") fails its CRC-32C check (stored " + hex32(stored) +
                                                ", computed " + hex32(computed) + "): the file is damaged");
    }
  }
  block_first_ = page;
  block_pages_ = pages;
  return block_.data();
}

Status PagedReader::read(std::uint64_t logical, std::uint8_t* out, std::size_t size) {
  if (logical > logical_length() || size > logical_length() - logical) {
    return make_error(Errc::invalid_data, path_.string() + ": a section reaches beyond the end of the file (logical byte " +
                                              std::to_string(logical + size) + " of " + std::to_string(logical_length()) + "): truncated");
  }
  while (size > 0) {
    const std::uint64_t page = logical / kPageData, offset = logical % kPageData;
    auto data = page_data(page);
    if (!data) return data.error();
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(size, kPageData - offset));
    std::memcpy(out, *data + offset, n);
    out += n;
    size -= n;
    logical += n;
  }
  return {};
}

Status PagedWriter::flush_page() {
  if (position_ <= kPageData) {
    first_page_ = page_;  // written last, with the header
  } else {
    put_crc(page_.data());
    if (std::fwrite(page_.data(), 1, kPageSize, file_) != kPageSize) return make_error(Errc::io_error, name_ + ": write failed (disk full?)");
  }
  page_.fill(0);
  return {};
}

Status PagedWriter::write(const std::uint8_t* data, std::size_t size) {
  if (position_ == 0 && std::fseek(file_, static_cast<long>(kPageSize), SEEK_SET) != 0) return make_error(Errc::io_error, name_ + ": seek failed");
  while (size > 0) {
    const std::uint64_t offset = position_ % kPageData;
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(size, kPageData - offset));
    std::memcpy(page_.data() + offset, data, n);
    data += n;
    size -= n;
    position_ += n;
    if (position_ % kPageData == 0) {
      if (Status s = flush_page(); !s) return s;
    }
  }
  return {};
}

Status PagedWriter::pad_to(std::uint64_t alignment) {
  static const std::uint8_t zeros[64] = {};
  while (position_ % alignment != 0) {
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(alignment - position_ % alignment, sizeof zeros));
    if (Status s = write(zeros, n); !s) return s;
  }
  return {};
}

Status PagedWriter::finish(const std::array<std::uint8_t, kFileHeaderSize>& header, std::uint64_t& physical_length) {
  if (position_ == 0 && std::fseek(file_, static_cast<long>(kPageSize), SEEK_SET) != 0) return make_error(Errc::io_error, name_ + ": seek failed");
  if (position_ % kPageData != 0 || position_ == 0) {
    const std::uint64_t pages = position_ / kPageData + 1;
    position_ = pages * kPageData;  // the rest of the page stays zero
    if (Status s = flush_page(); !s) return s;
  }
  physical_length = position_ / kPageData * kPageSize;
  std::memcpy(first_page_.data(), header.data(), header.size());
  put_crc(first_page_.data());
  if (std::fseek(file_, 0, SEEK_SET) != 0 || std::fwrite(first_page_.data(), 1, kPageSize, file_) != kPageSize) {
    return make_error(Errc::io_error, name_ + ": write failed (disk full?)");
  }
  return {};
}

int bits_for_range(std::int64_t minimum, std::int64_t maximum) {
  const auto span = static_cast<std::uint64_t>(maximum) - static_cast<std::uint64_t>(minimum);  // maximum - minimum, mod 2^64
  int bits = 0;
  while (bits < 64 && (span >> bits) != 0) ++bits;
  return bits;
}

}  // namespace e57
}  // namespace tlsbim

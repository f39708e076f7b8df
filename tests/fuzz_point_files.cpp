// libFuzzer target for the scan-file readers (PCD, PLY, PTX, XYZ, E57): any bytes must
// read to scans or to one printable error line, never a crash, a hang or an allocation the
// file cannot back. The readers take paths, so each input is written to a file in /dev/shm
// under the extension the build chose (TLSBIM_FUZZ_EXTENSION). For E57, an input whose
// first byte is odd gets its page CRCs recomputed, so that mutations reach past page 0.
// Built only with Clang and -DTLSBIM_BUILD_FUZZERS=ON; see docs/fuzzing.md.
#include <unistd.h>

#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "tlsbim/common/e57_io.hpp"
#include "tlsbim/common/point_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/dev/shm/tlsbim-fuzz-" + std::to_string(::getpid()) + TLSBIM_FUZZ_EXTENSION;
  std::vector<std::uint8_t> bytes(data, data + size);
  if (std::string(TLSBIM_FUZZ_EXTENSION) == ".e57" && size > 0 && (data[0] & 1u) != 0) {
    for (std::size_t page = 0; page + 1024 <= bytes.size(); page += 1024) {
      const std::uint32_t c = tlsbim::crc32c(bytes.data() + page, 1020);
      for (int i = 0; i < 4; ++i) bytes[page + 1020 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(c >> (24 - 8 * i));
    }
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return 0;
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
  const tlsbim::Status s = tlsbim::for_each_scan(path, {}, [](tlsbim::FileScan&& scan) -> tlsbim::Status {
    if (!tlsbim::is_consistent(scan.cloud_scan)) __builtin_trap();
    for (const auto& p : scan.cloud_scan.points) {
      if (!p.allFinite()) __builtin_trap();  // non-finite points are dropped and counted
    }
    return {};
  });
  if (!s) {
    const std::string& m = s.error().message;
    if (m.empty() || m.find('\n') != std::string::npos) __builtin_trap();
    for (char c : m) {
      if (!std::isprint(static_cast<unsigned char>(c))) __builtin_trap();
    }
  }
  return 0;
}

// Runs a fuzz harness (LLVMFuzzerTestOneInput) over every file of a corpus directory, for
// builds without libFuzzer: ctest replays the checked-in corpora this way (docs/fuzzing.md).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  std::size_t inputs = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(argv[1], ec)) {
    if (!entry.is_regular_file()) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
    ++inputs;
  }
  if (ec || inputs == 0) {
    std::fprintf(stderr, "%s: no corpus files%s%s\n", argv[1], ec ? ": " : "", ec ? ec.message().c_str() : "");
    return 1;
  }
  std::printf("%s: %zu inputs replayed, no crash\n", argv[1], inputs);
  return 0;
}

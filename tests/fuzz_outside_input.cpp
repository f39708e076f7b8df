// Fuzz harnesses for every parser of outside input, one per TLSBIM_FUZZ_TARGET: each input
// must give a value or an error, never an exception, a crash or undefined behaviour. Built as
// libFuzzer targets with Clang (-DTLSBIM_BUILD_FUZZERS=ON, the library instrumented too), and
// in every build as fuzz_replay_<target>, which runs the checked-in corpus under ctest
// (tests/corpus/<target>/; docs/fuzzing.md).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>

#if TLSBIM_FUZZ_JOURNAL
#include "tlsbim/acquisition/journal.hpp"
#elif TLSBIM_FUZZ_SESSION || TLSBIM_FUZZ_TAGS
#include "tlsbim/acquisition/session.hpp"
#elif TLSBIM_FUZZ_POSES
#include "tlsbim/evaluation/registration_metrics.hpp"
#elif TLSBIM_FUZZ_MODBUS_REQUEST
#include "tlsbim/devices/tls/modbus_request.hpp"
#include "tlsbim/devices/tls/register_map.hpp"
#elif TLSBIM_FUZZ_SCENE
#include "tlsbim/scene/scene_loader.hpp"
#elif TLSBIM_FUZZ_STATION_CONFIG
#include "tlsbim/acquisition/station_config.hpp"
#elif TLSBIM_FUZZ_RFID_RESPONDER
#include "tlsbim/simulators/rfid/iso_host_responder.hpp"
#include "tlsbim/simulators/rfid/rfid_simulator.hpp"
#else
#error "define one TLSBIM_FUZZ_<TARGET>"
#endif

namespace {

// A directory of this process's own for the parsers that read files.
const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("tlsbim-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

[[maybe_unused]] std::filesystem::path write(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const auto path = scratch() / name;
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace tlsbim;
#if TLSBIM_FUZZ_JOURNAL
  (void)acq::Journal::open(write("journal.jsonl", data, size));
#elif TLSBIM_FUZZ_SESSION
  write("session.json", data, size);
  (void)acq::read_session(scratch());
#elif TLSBIM_FUZZ_TAGS
  // tags/000.json through the session writer that reads it back on resume.
  static const bool made = [] {
    std::filesystem::create_directories(scratch() / "tags");
    std::ofstream(scratch() / "session.json") << R"({"format":"tlsbim-session/1","scene":"fuzz","stations":[]})";
    return true;
  }();
  (void)made;
  write("tags/000.json", data, size);
  if (auto writer = acq::SessionWriter::open(scratch())) (void)writer->read_tags(0);
#elif TLSBIM_FUZZ_POSES
  (void)eval::read_station_poses(write("poses.json", data, size));
#elif TLSBIM_FUZZ_MODBUS_REQUEST
  namespace mb = dev::tls::modbus;
  if (size < mb::kMbapSize) return 0;
  const mb::Mbap header = mb::decode_mbap(std::span<const std::uint8_t, mb::kMbapSize>(data, mb::kMbapSize));
  if (mb::check_mbap(header) != mb::MbapVerdict::ok) return 0;
  const std::span<const std::uint8_t> pdu(data + mb::kMbapSize, std::min(size - mb::kMbapSize, header.pdu_size()));
  const auto code = mb::request_exception(pdu);
  if (code && *code != mb::kIllegalFunction && *code != mb::kIllegalDataAddress && *code != mb::kIllegalDataValue) __builtin_trap();
  if (!code && pdu.size() >= 5) {
    // A served request lies inside the map: the simulator's mapping is never read out of bounds.
    const int first = (pdu[1] << 8) | pdu[2];
    if (first < 0 || first >= dev::tls::reg::kInputRegisterCount) __builtin_trap();
  }
#elif TLSBIM_FUZZ_SCENE
  (void)sim::parse_scene(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.yaml");
#elif TLSBIM_FUZZ_STATION_CONFIG
  // The config may include another file: a fixed one next to it that the input can name.
  static const bool made = [] {
    std::ofstream(scratch() / "base.yaml") << "robot: {can_interface: vcan0}\nretries: {attempts: 3}\n";
    return true;
  }();
  (void)made;
  (void)acq::load_station_config(write("station.yaml", data, size));
#elif TLSBIM_FUZZ_RFID_RESPONDER
  // A client's bytes to the simulated reader: every answer is a whole frame that decodes, and
  // the buffer keeps at most one incomplete frame. Twenty tags, so that inventories page.
  namespace rfid = dev::rfid;
  sim::IsoHostResponder responder(0x00, sim::RfidSimulatorConfig{}.info, 8, [] {
    std::vector<rfid::Transponder> tags(20);
    for (std::size_t i = 0; i < tags.size(); ++i) {
      tags[i].id = rfid::Bytes(12, static_cast<std::uint8_t>(i));
      tags[i].antennas.push_back({1, static_cast<std::uint8_t>(40 + i)});
    }
    return tags;
  });
  rfid::Bytes in(data, data + size);
  for (const rfid::Bytes& answer : responder.serve(in)) {
    if (!rfid::decode_frame(answer)) __builtin_trap();
  }
  if (in.size() > size) __builtin_trap();
#endif
  return 0;
}

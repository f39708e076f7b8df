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
#elif TLSBIM_FUZZ_ROBOT_SIMULATOR
#include <linux/can.h>

#include <chrono>
#include <cstring>

#include "tlsbim/common/clock.hpp"
#include "tlsbim/devices/can/memory_can_bus.hpp"
#include "tlsbim/devices/robot/agilex_codec.hpp"
#include "tlsbim/simulators/robot/robot_simulator.hpp"
#elif TLSBIM_FUZZ_CAN_HUB
#include <chrono>

#include "tlsbim/devices/can/virtual_can_channel.hpp"
#include "tlsbim/devices/can/virtual_can_hub.hpp"
#elif TLSBIM_FUZZ_TLS_STREAM_SERVER
#include <poll.h>
#include <sys/socket.h>

#include <chrono>

#include "tlsbim/devices/tls/stream_codec.hpp"
#include "tlsbim/devices/tls/tcp_socket.hpp"
#include "tlsbim/simulators/tls/tls_unit_simulator.hpp"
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

#if TLSBIM_FUZZ_CAN_HUB
// One hub and two nodes for the whole run, as a bus lives on while its nodes talk.
struct HubAndNodes {
  std::unique_ptr<tlsbim::dev::VirtualCanHub> hub;
  std::unique_ptr<tlsbim::dev::VirtualCanChannel> sender, listener;
};
HubAndNodes& hub_and_nodes() {
  static HubAndNodes h = [] {
    HubAndNodes made;
    tlsbim::dev::VirtualCanHubConfig config;
    config.path = (scratch() / "hub.sock").string();
    made.hub = std::move(tlsbim::dev::VirtualCanHub::start(config)).value();
    made.sender = std::move(tlsbim::dev::VirtualCanChannel::connect(config.path)).value();
    made.listener = std::move(tlsbim::dev::VirtualCanChannel::connect(config.path)).value();
    return made;
  }();
  return h;
}
#elif TLSBIM_FUZZ_TLS_STREAM_SERVER
// One simulated unit (a closed box to scan) for the whole run.
std::uint16_t stream_port() {
  static tlsbim::sim::WorldState world;
  static const std::unique_ptr<tlsbim::sim::TlsUnitSimulator> unit = [] {
    tlsbim::TriangleMesh box = tlsbim::make_box({-2.0f, -2.0f, -1.0f}, {2.0f, 2.0f, 2.0f}, 0);
    tlsbim::sim::TlsUnitSimulatorConfig config;
    config.threads = 1;
    return std::move(tlsbim::sim::TlsUnitSimulator::start(box, world, config)).value();
  }();
  return unit->data_port();
}
#endif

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
#elif TLSBIM_FUZZ_ROBOT_SIMULATOR
  // A CAN node's frames to the simulated base, 16 bytes (one struct can_frame) each with a
  // step of its physics between them, on a virtual clock and an in-process bus: every frame
  // the base publishes must decode, whatever it was told.
  namespace agx = dev::agx;
  VirtualClock clock;
  dev::MemoryCanBus bus("fuzz");
  auto base_node = bus.attach("base");
  auto client = bus.attach("client");
  sim::WorldState world;
  sim::RobotSimulatorConfig config;
  config.clock = &clock;
  sim::RobotSimulator base(*base_node, world, config);
  for (std::size_t at = 0; at + sizeof(can_frame) <= size; at += sizeof(can_frame)) {
    can_frame frame{};
    std::memcpy(&frame, data + at, sizeof frame);
    frame.len = static_cast<__u8>(frame.len % (CAN_MAX_DLEN + 1));
    (void)client->send(frame, std::chrono::milliseconds(0));
    clock.sleep_for(std::chrono::milliseconds(10));
  }
  clock.sleep_for(std::chrono::milliseconds(600));  // past the watchdog
  for (;;) {
    auto f = client->receive(std::chrono::milliseconds(0));
    if (!f) break;
    const canid_t id = f->can_id & CAN_SFF_MASK;
    bool decodes = true;
    if (id == agx::kSystemStateId) decodes = agx::decode_system_state(*f).ok();
    else if (id == agx::kMotionStateId) decodes = agx::decode_motion_state(*f).ok();
    else if (id == agx::kOdometryId) decodes = agx::decode_odometry(*f).ok();
    else if (id >= agx::kActuatorStateId && id < agx::kActuatorStateId + agx::kActuatorCount) decodes = agx::decode_actuator_state(*f).ok();
    if (!decodes) __builtin_trap();
  }
#elif TLSBIM_FUZZ_CAN_HUB
  // Datagrams from a node, each a length byte and that many bytes: whatever they are, the hub
  // forwards or drops them and stays up; a good frame sent after them still gets through.
  // The listener reads as it goes (a node that never reads fills its socket, and the hub then
  // drops frames for it, as a bus drops them for a controller in overrun).
  HubAndNodes& h = hub_and_nodes();
  for (std::size_t at = 0; at < size;) {
    const std::size_t n = std::min<std::size_t>(data[at], size - at - 1);
    (void)h.sender->send_raw(data + at + 1, n, std::chrono::milliseconds(10));
    at += 1 + n;
    for (;;) {
      auto f = h.listener->receive(std::chrono::milliseconds(0));
      if (!f && f.error().code == dev::DeviceErrc::timeout) break;
    }
  }
  const can_frame probe = dev::make_can_frame(0x7AB, reinterpret_cast<const unsigned char*>("probe"), 5);
  if (!h.sender->send(probe, std::chrono::milliseconds(100))) __builtin_trap();
  for (;;) {
    auto f = h.listener->receive(std::chrono::milliseconds(1000));
    if (!f && f.error().code == dev::DeviceErrc::bad_frame) continue;  // a forwarded broken datagram
    if (!f) __builtin_trap();                                           // the hub stopped forwarding
    if ((f->can_id & CAN_SFF_MASK) == 0x7AB && f->len == 5) break;
  }
#elif TLSBIM_FUZZ_TLS_STREAM_SERVER
  // A client's bytes on the unit's data port: the server answers, refuses or hangs up, and
  // goes on serving: a well-formed request after them gets a frame.
  const std::uint16_t port = stream_port();
  {
    auto client = dev::tls::TcpSocket::connect("127.0.0.1", port, std::chrono::milliseconds(1000));
    if (!client) __builtin_trap();
    (void)client->write_all({data, size}, std::chrono::milliseconds(100));
    // Half-closed: a request cut short ends at once (the server reads EOF, not its request
    // timeout), and the server's own close ends the read below. A short poll here would cost
    // its whole timeout on every input that draws no answer (5 ms: 200 inputs/s at most).
    ::shutdown(client->fd(), SHUT_WR);
    pollfd p{client->fd(), POLLIN, 0};
    std::uint8_t sink[4096];
    while (::poll(&p, 1, 1000) > 0 && ::recv(client->fd(), sink, sizeof sink, 0) > 0) {
    }
  }
  auto client = dev::tls::TcpSocket::connect("127.0.0.1", port, std::chrono::milliseconds(1000));
  if (!client) __builtin_trap();
  const auto request = dev::tls::encode_request({12345, 0});  // no such scan: a refusal frame
  if (!client->write_all(request, std::chrono::milliseconds(1000))) __builtin_trap();
  std::uint8_t header[dev::tls::kFrameHeaderSize];
  if (!client->read_exact(header, std::chrono::milliseconds(2000))) __builtin_trap();
#endif
  return 0;
}

// tlsbim sim: the scene's device simulators as real peers on real endpoints — the robot base
// on a virtual CAN bus (AF_UNIX SOCK_SEQPACKET), the RFID reader on a pseudo-terminal and a
// TCP port, the TLS unit on Modbus TCP plus its data port — all sharing the robot's true
// pose. Prints the endpoints as YAML a station config can include and runs until interrupted.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <sstream>

#include "commands.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/can/virtual_can_channel.hpp"
#include "tlsbim/devices/can/virtual_can_hub.hpp"
#include "tlsbim/simulators/rfid/rfid_simulator.hpp"
#include "tlsbim/simulators/robot/robot_simulator.hpp"
#include "tlsbim/simulators/scene_loader.hpp"
#include "tlsbim/simulators/scene_mesh.hpp"
#include "tlsbim/simulators/tls/tls_unit_simulator.hpp"

namespace tlsbim::app {
namespace {

namespace fs = std::filesystem;

struct Faults {
  dev::CanFaults can;
  sim::RfidFaults rfid;
  sim::TlsFaults tls;
};

// One fault: "device.key[=value]", e.g. can.drop=0.1, can.delay_ms=5, rfid.corrupt_crc=0.2,
// rfid.silent, tls.cut_stream_after_blocks=3, tls.drop_modbus_at_request=5.
Status apply_fault(const std::string& spec, Faults& f) {
  const auto eq = spec.find('=');
  const std::string key = spec.substr(0, eq);
  const std::string text = eq == std::string::npos ? "1" : spec.substr(eq + 1);
  double v = 0.0;
  try {
    std::size_t used = 0;
    v = std::stod(text, &used);
    if (used != text.size()) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    return make_error(Errc::invalid_argument, "--fault " + spec + ": '" + text + "' is not a number");
  }
  const auto as_int = [&] { return static_cast<int>(v); };
  if (key == "can.drop") f.can.drop_probability = v;
  else if (key == "can.delay_ms") f.can.delay = std::chrono::microseconds(static_cast<long>(v * 1000));
  else if (key == "can.jitter_ms") f.can.delay_jitter = std::chrono::microseconds(static_cast<long>(v * 1000));
  else if (key == "rfid.corrupt_crc") f.rfid.corrupt_crc = v;
  else if (key == "rfid.truncate") f.rfid.truncate = v;
  else if (key == "rfid.garbage") f.rfid.garbage = v;
  else if (key == "rfid.silent") f.rfid.silent = v != 0.0;
  else if (key == "rfid.disconnect_next") f.rfid.disconnect_next = as_int();
  else if (key == "tls.exception_input_register") f.tls.exception_input_register = as_int();
  else if (key == "tls.exception_holding_register") f.tls.exception_holding_register = as_int();
  else if (key == "tls.drop_modbus_at_request") f.tls.drop_modbus_at_request = as_int();
  else if (key == "tls.cut_stream_after_blocks") f.tls.cut_stream_after_blocks = as_int();
  else if (key == "tls.garbage_after_blocks") f.tls.garbage_after_blocks = as_int();
  else {
    return make_error(Errc::invalid_argument, "--fault " + spec + ": unknown fault '" + key +
                                                  "' (see docs/cli/sim.md for the list)");
  }
  return {};
}

}  // namespace

int run_sim(const GlobalOptions& global, const SimOptions& options) {
  auto path = sim::find_scene(options.scene);
  if (!path) return fail(path.error());
  auto scene = sim::load_scene(path.value());
  if (!scene) return fail(scene.error());
  Faults faults;
  for (const auto& spec : options.faults) {
    if (Status s = apply_fault(spec, faults); !s) return fail(s.error());
  }
  const fs::path dir = options.dir.empty() ? fs::temp_directory_path() / ("tlsbim-sim-" + std::to_string(::getpid())) : fs::path(options.dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return fail(dir.string() + ": cannot create: " + ec.message());

  // Block the stop signals before any thread starts, so that only sigwait below sees them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  const auto& start = scene->robot.start;
  const int start_room = scene->room_at(start.x(), start.y());
  const double floor = start_room >= 0 ? scene->rooms[static_cast<std::size_t>(start_room)].floor : 0.0;
  sim::WorldState world(pose_from_xyz_yaw(start.x(), start.y(), floor, deg_to_rad(start.z())));

  dev::VirtualCanHubConfig hub_config;
  hub_config.path = (dir / "can.sock").string();
  hub_config.faults = faults.can;
  auto hub = dev::VirtualCanHub::start(hub_config);
  if (!hub) return fail(hub.error());
  auto robot_node = dev::VirtualCanChannel::connect(hub_config.path);
  if (!robot_node) return fail(robot_node.error());
  sim::RobotSimulatorConfig robot_config;
  robot_config.model = scene->robot;
  robot_config.time_scale = options.time_scale;
  robot_config.seed = scene->seed;
  sim::RobotSimulator robot(*robot_node.value(), world, robot_config);

  sim::RfidSimulatorConfig rfid_config;
  rfid_config.faults = faults.rfid;
  auto rfid = sim::RfidSimulator::start(*scene, world, rfid_config);
  if (!rfid) return fail(rfid.error());

  sim::TlsUnitSimulatorConfig tls_config;
  tls_config.scanner = scene->scanner;
  tls_config.seed = scene->seed;
  tls_config.threads = global.threads;
  tls_config.faults = faults.tls;
  auto tls = sim::TlsUnitSimulator::start(sim::build_scene_mesh(*scene), world, tls_config);
  if (!tls) return fail(tls.error());

  std::printf("# tlsbim sim: scene %s; stop with Ctrl-C\n", scene->name.c_str());
  std::printf("scene: %s\nscene_file: %s\n", scene->name.c_str(), fs::absolute(path.value()).c_str());
  std::printf("robot:\n  can_bus: %s\n  time_scale: %g\n", hub.value()->path().c_str(), options.time_scale);
  std::printf("rfid:\n  pty: %s\n  tcp: {host: 127.0.0.1, port: %u}\n", rfid.value()->pty_path().c_str(),
              static_cast<unsigned>(rfid.value()->tcp_port()));
  std::printf("tls:\n  modbus: {host: 127.0.0.1, port: %u}\n  data: {host: 127.0.0.1, port: %u}\n",
              static_cast<unsigned>(tls.value()->modbus_port()), static_cast<unsigned>(tls.value()->data_port()));
  std::printf("# end of endpoints\n");
  std::fflush(stdout);

  if (options.duration_s > 0) {
    const timespec limit{static_cast<time_t>(options.duration_s),
                         static_cast<long>((options.duration_s - std::floor(options.duration_s)) * 1e9)};
    sigtimedwait(&stop_signals, nullptr, &limit);
  } else {
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
  }
  tls.value()->stop();
  rfid.value()->stop();
  hub.value().reset();  // removes the bus socket
  if (options.dir.empty()) fs::remove_all(dir, ec);
  std::fprintf(stderr, "tlsbim sim: stopped\n");
  return 0;
}

}  // namespace tlsbim::app

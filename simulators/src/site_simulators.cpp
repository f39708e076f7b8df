#include "tlsbim/simulators/site_simulators.hpp"

#include "tlsbim/scene/floor_obstacles.hpp"

#include <cmath>
#include <sstream>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/can/virtual_can_channel.hpp"
#include "tlsbim/scene/scene_mesh.hpp"

namespace tlsbim::sim {

Status apply_fault_spec(const std::string& spec, SiteFaults& f) {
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
  else if (key == "rfid.corrupt_next") f.rfid.corrupt_next = as_int();
  else if (key == "rfid.truncate_next") f.rfid.truncate_next = as_int();
  else if (key == "rfid.garbage_next") f.rfid.garbage_next = as_int();
  else if (key == "rfid.clean_first") f.rfid.clean_first = as_int();
  else if (key == "tls.exception_input_register") f.tls.exception_input_register = as_int();
  else if (key == "tls.exception_holding_register") f.tls.exception_holding_register = as_int();
  else if (key == "tls.drop_modbus_at_request") f.tls.drop_modbus_at_request = as_int();
  else if (key == "tls.cut_stream_after_blocks") f.tls.cut_stream_after_blocks = as_int();
  else if (key == "tls.cut_stream_times") f.tls.cut_stream_times = as_int();
  else if (key == "tls.garbage_after_blocks") f.tls.garbage_after_blocks = as_int();
  else if (key == "tls.hold_scan_after_rows") f.tls.hold_scan_after_rows = as_int();
  else {
    return make_error(Errc::invalid_argument, "--fault " + spec + ": unknown fault '" + key + "' (see docs/cli/sim.md for the list)");
  }
  return {};
}

struct SiteSimulators::Impl {
  std::string scene_name;
  std::filesystem::path scene_file;
  ScannerModel scanner;
  double time_scale = 1.0;
  TriangleMesh mesh_world;
  std::unique_ptr<WorldState> world;
  std::unique_ptr<dev::VirtualCanHub> hub;
  std::unique_ptr<dev::MemoryCanBus> memory_bus;
  std::string can_bus;  // the hub's path, or empty
  std::unique_ptr<dev::CanChannel> robot_node;
  std::unique_ptr<RobotSimulator> robot;
  std::unique_ptr<RfidSimulator> rfid;
  std::unique_ptr<TlsUnitSimulator> tls;
};

SiteSimulators::SiteSimulators(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

SiteSimulators::~SiteSimulators() {
  if (impl_->tls) impl_->tls->stop();
  if (impl_->rfid) impl_->rfid->stop();
  impl_->robot.reset();  // before its bus node and the hub
  impl_->robot_node.reset();
  impl_->hub.reset();  // removes the socket
  impl_->memory_bus.reset();
}

Result<std::unique_ptr<SiteSimulators>> SiteSimulators::start(const Scene& scene, const std::filesystem::path& scene_file,
                                                              const SiteSimulatorsConfig& config) {
  auto impl = std::make_unique<Impl>();
  impl->scene_name = scene.name;
  impl->scene_file = std::filesystem::absolute(scene_file);
  impl->scanner = scene.scanner;
  impl->time_scale = config.time_scale;
  const auto& start = scene.robot.start;
  const int start_room = scene.room_at(start.x(), start.y());
  const double floor = start_room >= 0 ? scene.rooms[static_cast<std::size_t>(start_room)].floor : 0.0;
  impl->world = std::make_unique<WorldState>(pose_from_xyz_yaw(start.x(), start.y(), floor, deg_to_rad(start.z())));

  if (config.in_process_bus) {
    if (config.faults.can.any()) {
      return make_error(Errc::invalid_argument, "CAN faults (can.*) need the hub's socket bus, not the in-process one");
    }
    impl->memory_bus = std::make_unique<dev::MemoryCanBus>("robot");
    impl->robot_node = impl->memory_bus->attach("base");
    impl->can_bus = "mem:robot";  // for the record: no other process can reach it
  } else {
    dev::VirtualCanHubConfig hub_config;
    hub_config.path = (config.dir / "can.sock").string();
    hub_config.faults = config.faults.can;
    auto hub = dev::VirtualCanHub::start(hub_config);
    if (!hub) return std::move(hub).error();
    impl->hub = std::move(hub).value();
    impl->can_bus = hub_config.path;
    auto node = dev::VirtualCanChannel::connect(hub_config.path);
    if (!node) return std::move(node).error();
    impl->robot_node = std::move(node).value();
  }
  RobotSimulatorConfig robot_config;
  robot_config.model = scene.robot;
  robot_config.time_scale = config.clock ? 1.0 : config.time_scale;  // virtual time needs no speed-up
  robot_config.clock = config.clock;
  robot_config.seed = scene.seed;
  if (config.obstacles) robot_config.obstacles = std::make_shared<const FloorObstacles>(floor_obstacles(scene));
  impl->robot = std::make_unique<RobotSimulator>(*impl->robot_node, *impl->world, robot_config);

  RfidSimulatorConfig rfid_config;
  rfid_config.faults = config.faults.rfid;
  auto rfid = RfidSimulator::start(scene, *impl->world, rfid_config);
  if (!rfid) return std::move(rfid).error();
  impl->rfid = std::move(rfid).value();

  TlsUnitSimulatorConfig tls_config;
  tls_config.scanner = scene.scanner;
  tls_config.seed = scene.seed;
  tls_config.threads = config.threads;
  tls_config.faults = config.faults.tls;
  tls_config.clock = config.clock;
  impl->mesh_world = build_scene_mesh(scene);
  auto tls = TlsUnitSimulator::start(impl->mesh_world, *impl->world, tls_config);
  if (!tls) return std::move(tls).error();
  impl->tls = std::move(tls).value();
  return std::unique_ptr<SiteSimulators>(new SiteSimulators(std::move(impl)));
}

std::string SiteSimulators::endpoints_yaml() const {
  std::ostringstream y;
  y << "scene: " << impl_->scene_name << "\nscene_file: " << impl_->scene_file.string() << "\n";
  y << "robot:\n  can_bus: " << impl_->can_bus << "\n  time_scale: " << impl_->time_scale << "\n";
  y << "rfid:\n  pty: " << impl_->rfid->pty_path() << "\n  tcp: {host: 127.0.0.1, port: " << impl_->rfid->tcp_port() << "}\n";
  // The program that scans as the simulated head was set up (the scene's profile or --scanner-profile).
  y << "scanner: {horizontal_step_deg: " << impl_->scanner.horizontal_step_deg << ", vertical_step_deg: " << impl_->scanner.vertical_step_deg
    << "}\n";
  y << "tls:\n  modbus: {host: 127.0.0.1, port: " << impl_->tls->modbus_port() << "}\n  data: {host: 127.0.0.1, port: "
    << impl_->tls->data_port() << "}\n";
  return y.str();
}

const std::string& SiteSimulators::can_bus() const { return impl_->can_bus; }

Result<std::unique_ptr<dev::CanChannel>> SiteSimulators::robot_bus_node(const std::string& name) {
  if (impl_->memory_bus) return impl_->memory_bus->attach(name);
  auto node = dev::VirtualCanChannel::connect(impl_->can_bus);
  if (!node) return std::move(node).error();
  return std::unique_ptr<dev::CanChannel>(std::move(node).value());
}
const std::string& SiteSimulators::rfid_pty() const { return impl_->rfid->pty_path(); }
std::uint16_t SiteSimulators::rfid_tcp_port() const { return impl_->rfid->tcp_port(); }
std::uint16_t SiteSimulators::tls_modbus_port() const { return impl_->tls->modbus_port(); }
std::uint16_t SiteSimulators::tls_data_port() const { return impl_->tls->data_port(); }
const TriangleMesh& SiteSimulators::mesh_world() const { return impl_->mesh_world; }
WorldState& SiteSimulators::world() { return *impl_->world; }
RobotSimulator& SiteSimulators::robot() { return *impl_->robot; }
RfidSimulator& SiteSimulators::rfid() { return *impl_->rfid; }
TlsUnitSimulator& SiteSimulators::tls() { return *impl_->tls; }

}  // namespace tlsbim::sim

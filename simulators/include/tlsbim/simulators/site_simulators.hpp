// All of a scene's device simulators as real peers on real endpoints, sharing the robot's
// true pose: the robot base on a virtual CAN bus (AF_UNIX SOCK_SEQPACKET socket), the RFID
// reader on a pseudo-terminal and a loopback TCP port, the TLS unit on Modbus TCP plus its
// data port. `tlsbim sim` serves them to another process; the demo and the tests run them in
// their own process and talk to them through the real drivers.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/mesh.hpp"
#include "tlsbim/devices/can/memory_can_bus.hpp"
#include "tlsbim/devices/can/virtual_can_hub.hpp"
#include "tlsbim/simulators/rfid/rfid_simulator.hpp"
#include "tlsbim/simulators/robot/robot_simulator.hpp"
#include "tlsbim/scene/scene.hpp"
#include "tlsbim/simulators/tls/tls_unit_simulator.hpp"
#include "tlsbim/simulators/world_state.hpp"

namespace tlsbim::sim {

struct SiteFaults {
  dev::CanFaults can;
  RfidFaults rfid;
  TlsFaults tls;
};

// Applies one fault spec "device.key[=value]" (docs/cli/sim.md lists the keys).
Status apply_fault_spec(const std::string& spec, SiteFaults& faults);

struct SiteSimulatorsConfig {
  std::filesystem::path dir;  // holds the CAN bus socket (can.sock)
  double time_scale = 1.0;    // robot simulation seconds per wall second
  int threads = 0;            // ray-casting threads of the TLS unit, 0 = all cores
  SiteFaults faults;
  // The base stops at walls and furniture (floor_obstacles.hpp): a drive into one fails as
  // obstructed, which the session recovers from (back off, place by a scan, drive again).
  // Off: an open floor (the base drives through walls), for tests of something else.
  bool obstacles = true;
  // Every simulator's time (the robot's steps, the TLS unit's holds); null: the host's steady
  // clock. With a VirtualClock, set in_process_bus too, so that the driver shares the base's
  // bus without a socket between them (robot_bus_node) and the pair runs in lockstep.
  Clock* clock = nullptr;
  // The base on a MemoryCanBus in this process instead of the hub's socket (no CAN faults).
  bool in_process_bus = false;
};

class SiteSimulators {
 public:
  static Result<std::unique_ptr<SiteSimulators>> start(const Scene& scene, const std::filesystem::path& scene_file,
                                                       const SiteSimulatorsConfig& config);
  ~SiteSimulators();  // stops every simulator and removes the bus socket
  SiteSimulators(const SiteSimulators&) = delete;
  SiteSimulators& operator=(const SiteSimulators&) = delete;

  // The endpoints as YAML (scene, scene_file, robot, rfid, tls), a valid station config.
  std::string endpoints_yaml() const;

  const std::string& can_bus() const;  // the hub's socket path; "mem:robot" with in_process_bus
  // A node on the base's bus for a driver in this process (the memory bus, or the hub's).
  Result<std::unique_ptr<dev::CanChannel>> robot_bus_node(const std::string& name);
  const std::string& rfid_pty() const;
  std::uint16_t rfid_tcp_port() const;
  std::uint16_t tls_modbus_port() const;
  std::uint16_t tls_data_port() const;

  const TriangleMesh& mesh_world() const;  // the scene mesh the TLS unit casts against
  WorldState& world();
  RobotSimulator& robot();
  RfidSimulator& rfid();
  TlsUnitSimulator& tls();

  struct Impl;

 private:
  explicit SiteSimulators(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace tlsbim::sim

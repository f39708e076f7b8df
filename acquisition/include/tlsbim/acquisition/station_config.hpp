// The station config (docs/station-config.md): where the devices are, what the scanner is to
// scan, and the scan plan. `tlsbim sim` prints a file that is already a valid config (its
// endpoints plus the scene, whose plan, start and scanner fill what the file leaves out);
// a config for real hardware lists its own. Every error names the file, line and key.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/acquisition/retry.hpp"
#include "tlsbim/acquisition/session.hpp"

namespace tlsbim::acq {

struct RobotEndpoint {
  std::string can_bus;        // virtual bus socket path (tlsbim sim), or ...
  std::string can_interface;  // ... a SocketCAN interface such as "can0"
  double time_scale = 1.0;    // the base's clock against the wall clock (simulators only)
};

struct RfidEndpoint {
  std::string serial;  // a tty or pty path, or ...
  std::string tcp_host;  // ... a TCP reader (advanced frames), or ...
  std::uint16_t tcp_port = 0;
  bool usb = false;      // ... a USB reader (FEIG vendor id)
  int baud = 38400;
};

struct TlsEndpoint {
  std::string host = "127.0.0.1";
  std::uint16_t modbus_port = 0;  // the data port is read from the unit's registers
};

struct StationTimeouts {
  std::chrono::milliseconds drive{120000};     // one leg
  std::chrono::milliseconds settle{300};       // still for this long before scanning
  std::chrono::milliseconds scan{300000};      // one scan, start to last point downloaded
  std::chrono::milliseconds estop_wait{1800000};  // a pause for an e-stop before the station fails
};

struct StationConfig {
  std::filesystem::path file;  // where it was read from, for messages
  RobotEndpoint robot;
  RfidEndpoint rfid;
  TlsEndpoint tls;
  std::optional<ScannerProgram> scanner;      // default: the scene's scanner
  std::optional<Pose> T_base_scanner;         // default: the scene's scanner height
  std::optional<Eigen::Vector3d> start;       // robot at session start: x, y, yaw_deg (plan frame)
  std::vector<Eigen::Vector3d> plan;          // stations: x, y, yaw_deg (NaN: heading of arrival)
  std::string scene, scene_file;              // a simulated site: its plan, start and truth
  std::uint64_t seed = 0;
  RetryPolicy retries;
  StationTimeouts timeouts;
  int inventory_rounds_min = 3;               // inventories at each station, at least
  std::chrono::milliseconds inventory_period{100};  // between inventory rounds
  double max_linear_speed = 0.5, max_angular_speed = 0.8;  // m/s, rad/s
  bool localise = true;  // correct the odometry from each scan (ScanSessionOptions::localise)
};

// Reads a config; `include: FILE` (relative to the config) merges another one underneath.
Result<StationConfig> load_station_config(const std::filesystem::path& file);

// What is still missing for a run (devices, plan, scanner), as one message; empty when complete.
std::optional<Error> check_complete(const StationConfig& config);

}  // namespace tlsbim::acq

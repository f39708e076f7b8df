// A simulated TLS unit on loopback: a Modbus TCP server (libmodbus) with the register map of
// docs/devices/tls-modbus.md and the data-stream server of docs/devices/tls-stream.md. The
// start coil ray-casts the scene (TlsSimulator) at the robot's TRUE pose, WorldState ×
// T_base_scanner, with the programmed steps, and the data stream serves each block as soon as
// the rows holding its points are cast (a client may download while the scan runs). Blocks
// are kept so that a client can resume. Faults can be injected to exercise the driver's
// error paths.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "tlsbim/common/clock.hpp"
#include "tlsbim/common/error.hpp"
#include "tlsbim/common/mesh.hpp"
#include "tlsbim/devices/tls/tls_types.hpp"
#include "tlsbim/scene/scene.hpp"
#include "tlsbim/simulators/world_state.hpp"

namespace tlsbim::sim {

struct TlsFaults {
  int exception_input_register = -1;    // requests touching this input register get ...
  int exception_holding_register = -1;  // ... or this holding register get ...
  std::uint8_t exception_code = 0x04;   // ... this Modbus exception (0x04 server device failure)
  int drop_modbus_at_request = -1;      // closes the Modbus link on the n-th request (1-based) from now, once
  int cut_stream_after_blocks = -1;     // data connections send n blocks, half of the next, then close ...
  int cut_stream_times = 1;             // ... this many connections
  int garbage_after_blocks = -1;        // data connections send n blocks, then 64 garbage bytes, then close ...
  int garbage_times = 1;                // ... this many connections
  // The scan stalls once at least this many rows are cast and streamed (rows finish in groups
  // of up to 24): state stays scanning until set_faults() lifts it, or abort/stop.
  int hold_scan_after_rows = -1;
};

struct TlsUnitSimulatorConfig {
  std::string host = "127.0.0.1";
  std::uint16_t modbus_port = 0;  // 0: a free port, see modbus_port()
  std::uint16_t data_port = 0;    // 0: a free port, see data_port()
  ScannerModel scanner;           // noise, height, mixed pixels; the program overrides steps, FOV, range
  std::uint64_t seed = 1;         // scan n's noise: ScanOptions::seed = unit_scan_seed(seed, n)
  int threads = 0;                // ray-casting threads, 0 = hardware concurrency
  std::uint16_t points_per_block = 4096;
  dev::tls::TlsIdentity identity{"tlsbim", "SimTLS-360", "SIM-0001", 1, 2, 0, 1};
  TlsFaults faults;
  // A virtual clock stands still while a scan is cast (Clock::hold), so that the scan ends at
  // the same simulated moment however long the ray casting takes; null: no holds.
  Clock* clock = nullptr;
};

// Every scan its own noise, as a real head's: scan id n (1, 2, ... as start_scan numbers them)
// is cast with ScanOptions::seed = unit_scan_seed(config seed, n).
std::uint64_t unit_scan_seed(std::uint64_t seed, std::uint16_t scan_id);

class TlsUnitSimulator {
 public:
  // Listens on both ports and serves until stop() or destruction. `world` must outlive it.
  static Result<std::unique_ptr<TlsUnitSimulator>> start(const TriangleMesh& mesh_world, const WorldState& world,
                                                        const TlsUnitSimulatorConfig& config);
  virtual ~TlsUnitSimulator() = default;

  virtual std::uint16_t modbus_port() const = 0;
  virtual std::uint16_t data_port() const = 0;
  // Replaces the fault set; counters (requests, cut connections) restart.
  virtual void set_faults(const TlsFaults& faults) = 0;
  // Data frames written whole to data clients since start (end and refusal frames, cut or
  // garbled frames excluded): lets tests see a stream's progress from outside.
  virtual std::uint64_t blocks_sent() const = 0;
  // Closes every connection and joins every thread; prompt (within ~50 ms plus a running scan).
  virtual void stop() = 0;
};

}  // namespace tlsbim::sim

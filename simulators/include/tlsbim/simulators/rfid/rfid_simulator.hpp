// A simulated FEIG ISO-Host reader: serves a pseudo-terminal (standard frames, as a serial
// reader) and a loopback TCP port (advanced frames, as a LAN reader) on its own thread. Reads
// the tags of the scene's furniture around the robot's TRUE pose (WorldState) through
// RfidField, pages long answers with status 0x94, and injects faults on request.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/devices/rfid/iso_host_commands.hpp"
#include "tlsbim/simulators/rfid/rfid_field.hpp"
#include "tlsbim/simulators/world_state.hpp"

namespace tlsbim::sim {

struct RfidFaults {
  double corrupt_crc = 0.0, truncate = 0.0, garbage = 0.0;  // probability per answer
  int corrupt_next = 0, truncate_next = 0, garbage_next = 0;  // ... or exactly the next N answers
  int disconnect_next = 0;  // TCP: close the connection instead of the next N answers
  int clean_first = 0;      // answers sent intact before the *_next counts start
  bool silent = false;      // the reader stops answering
};

struct RfidSimulatorConfig {
  bool serve_pty = true;
  bool serve_tcp = true;
  std::uint16_t tcp_port = 0;           // on 127.0.0.1; 0 picks a free port
  std::uint8_t address = 0x00;          // COM-ADR; 255 always reaches it
  std::size_t page_size = 8;            // data sets per answer before "0x94 more data"
  dev::rfid::ReaderInfo info{0x0310, 0x00, 0x4C, 0x80, 0x0010, 1024, 1024};
  RfidFieldConfig field;
  RfidFaults faults;
};

class RfidSimulator {
 public:
  // Opens the pty and the port and starts serving. `world` must outlive the simulator.
  static Result<std::unique_ptr<RfidSimulator>> start(const Scene& scene, const WorldState& world, RfidSimulatorConfig config = {});
  ~RfidSimulator();  // stops
  RfidSimulator(const RfidSimulator&) = delete;
  RfidSimulator& operator=(const RfidSimulator&) = delete;

  void stop();                           // joins the thread; idempotent
  const std::string& pty_path() const;   // slave side, e.g. /dev/pts/7; empty without a pty
  std::uint16_t tcp_port() const;        // 0 without TCP
  void set_faults(const RfidFaults& faults);
  std::uint64_t answers_sent() const;    // frames (or broken bytes) written
  std::uint64_t inventories() const;     // read rounds made

 private:
  struct Impl;
  explicit RfidSimulator(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace tlsbim::sim

// The scan of a station: the configured program set, the scan started, its points downloaded
// while the unit scans, then checked against what the unit reports (state, point count) and
// the head's tilt read from its compensator. A second link to the unit watches the point
// count for the progress display and aborts a scan that runs past its timeout.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "tlsbim/acquisition/station_config.hpp"
#include "tlsbim/acquisition/station_devices.hpp"
#include "tlsbim/common/clock.hpp"
#include "tlsbim/common/progress.hpp"

namespace tlsbim::acq {

struct ScanOutcome {
  PointCloud cloud;                         // scanner frame
  std::optional<Inclination> inclination;   // the compensator's, when it was in range
  double scanning_s = 0.0;                  // start until the unit left `scanning`
  double transfer_s = 0.0;                  // the rest of the download
};

class StationScanner {
 public:
  StationScanner(StationDevices& devices, Clock& clock, const StationConfig& config)
      : devices_(devices), clock_(clock), config_(config) {}

  Status connect();                // otherwise the first scan connects
  Result<std::string> describe();  // vendor, model, serial, firmware and endpoint
  void drop() { unit_.reset(); }   // a new Modbus link and data stream at the next scan
  // `status_label` is polled for the progress line while the scan runs.
  Result<ScanOutcome> scan(const std::string& label, ProgressReporter* progress, const std::function<std::string()>& status_label);

 private:
  std::string where() const;
  Status verify(std::uint16_t scan_id, const PointCloud& cloud);
  Result<std::optional<Inclination>> read_inclination(const std::string& label);

  StationDevices& devices_;
  Clock& clock_;
  const StationConfig& config_;
  std::unique_ptr<dev::tls::TlsUnit> unit_;
};

// Rays of a program, the most points its scan can hold (docs/tls-simulator.md: a row per
// horizontal step through 360 deg, the vertical field of view swept with both ends included).
std::size_t expected_points(const ScannerProgram& p);

std::string seconds_text(std::chrono::milliseconds t);  // "0.5 s", for messages

}  // namespace tlsbim::acq

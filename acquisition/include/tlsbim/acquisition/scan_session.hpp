// The scanning session through the devices (docs/acquisition.md): for each planned station,
// drive the base there (closed loop on odometry) and wait until it is still; run the TLS scan
// and an RFID inventory loop concurrently; download the scan; store scan, odometry pose and
// tag reads. Every finished step is durable (scan file renamed into place, journal fsynced)
// so that a run killed at any moment resumes at its first unfinished step. A device that
// fails is reconnected and its step retried with back-off; an e-stop pauses the session until
// it is cleared; a station that still fails is recorded as failed and the session goes on.
// Which failures are retried, fail the station or stop the session: retry.hpp.
#pragma once

#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/acquisition/journal.hpp"
#include "tlsbim/acquisition/station_config.hpp"
#include "tlsbim/acquisition/station_devices.hpp"
#include "tlsbim/common/clock.hpp"

namespace tlsbim::acq {

struct ScanSessionOptions {
  bool resume = false;  // continue the session in the directory (it must exist)
  bool quiet = false;   // no progress bar (it is drawn only on a terminal anyway)
  Clock* clock = nullptr;  // every wait, back-off and time stamp of the session; default: the host's
  // Called on the session thread after every journaled step (the demo records true poses).
  std::function<void(const JournalEntry&)> on_step;
  // Places a stored scan (scanner frame) in the plan frame from its odometry prior, e.g. by
  // matching it to earlier scans; nullopt when it cannot. The base's odometry then continues
  // from the placed pose, so that drift does not carry into the next legs (config.localise).
  std::function<std::optional<Pose>(int station, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior)> localise;
};

struct ScanSessionSummary {
  std::size_t stations = 0, done = 0, failed = 0;
  std::size_t already_done = 0;  // finished by an earlier run of a resumed session
  std::vector<std::string> retries;   // "station 2 scan (attempt 2/3): <why>"
  std::vector<std::string> failures;  // "station 3: <why>"
  std::vector<std::string> pauses;    // "station 1: e-stop engaged, paused 4.2 s"
  std::size_t points = 0, tag_reads = 0, distinct_tags = 0;  // of the stations this run finished
  // On the session's clock (ScanSessionOptions::clock): simulated seconds on a VirtualClock,
  // where computing (localising) takes none.
  double seconds = 0.0;        // this run
  double drive_seconds = 0.0;  // waiting on the base (driving, settling)
  double scan_seconds = 0.0;   // waiting on the scanner (start coil until the unit leaves scanning)
  double transfer_seconds = 0.0;  // downloading scans (the part after the last row)
  double localise_seconds = 0.0;  // placing scans (ScanSessionOptions::localise)
};

Result<ScanSessionSummary> run_scan_session(const StationConfig& config, const std::filesystem::path& session_dir,
                                            StationDevices& devices, const ScanSessionOptions& options = {});

// The final summary for operators: done, retried, failed, paused, and the times.
void print_summary(std::FILE* out, const ScanSessionSummary& summary);

}  // namespace tlsbim::acq

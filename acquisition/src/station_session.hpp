// The scan session proper (scan_session.hpp): per station a step machine
//   drive -> scan || inventory -> store -> localise -> done
// whose finished steps are journaled, so that a resumed run skips them. Every step runs under
// the one retry rule (retry.hpp); an error that outlasts it fails its station or, by its
// failure class, the session. Private to acquisition/.
#pragma once

#include <filesystem>
#include <mutex>
#include <optional>

#include "base_tracker.hpp"
#include "station_scanner.hpp"
#include "tag_inventory.hpp"
#include "tlsbim/acquisition/scan_session.hpp"

namespace tlsbim::acq {

std::string station_label(int index, std::size_t n);  // "station 3/5", "start" for -1

class StationSession {
 public:
  StationSession(const StationConfig& config, const std::filesystem::path& dir, const ScanSessionOptions& options,
                 StationDevices& devices, Clock& clock, SessionWriter& writer, Journal& journal, double epoch_s);

  Result<ScanSessionSummary> run();

 private:
  // Session (station_session.cpp).
  Status start_base();
  Status connect_devices();
  void reference_scan();
  Status run_stations();
  Status record_failed_station(int index, const Error& why);
  Status finish();

  // One station (station_steps.cpp).
  Status run_station(int index);
  Status scan_and_store(int index, const Pose& T_world_scan_prior);
  Status store_inventory(int index, InventoryOutcome inventory, StationRecord& record);
  Status localise(int index, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior);
  Result<std::optional<Pose>> place_base(int index, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior);
  Result<ScanOutcome> scan(int index, int& attempts);

  // Driving (drive_step.cpp).
  Status drive(int index, int& attempts);
  Status drive_once(int index);
  Status wait_until_still(dev::MobileBase& base);
  Status pause_for_estop(int index);
  Result<bool> recover_from_obstruction(int index);

  // Records.
  Status journal(Step step, int station, std::size_t count = 0, std::string detail = {}, std::optional<Pose> T = {},
                 std::optional<Inclination> inclination = {});
  void note_retry(const std::string& what, int retry, const Error& why);
  double session_time_s() const { return clock_.unix_seconds() - epoch_s_; }
  std::string label(int index) const { return station_label(index, config_.plan.size()); }
  std::chrono::milliseconds scaled(std::chrono::milliseconds base_time) const;  // the base's clock to ours

  const StationConfig& config_;
  const ScanSessionOptions& options_;
  Clock& clock_;
  SessionWriter& writer_;
  Journal& journal_;
  double epoch_s_;
  std::mutex summary_mutex_;  // the inventory thread notes retries
  ScanSessionSummary summary_;
  BaseTracker tracker_;
  StationScanner scanner_;
  TagInventory inventory_;
  std::unique_ptr<ProgressReporter> progress_;
  double last_scan_s_ = 0.0;  // scan and download of the latest scan, for its rate
};

}  // namespace tlsbim::acq

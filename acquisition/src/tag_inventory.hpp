// The RFID inventory of a station, run as rounds on its own thread while the station scans:
// at least inventory_rounds_min of them, one every inventory_period, until finish(). A round
// that fails is retried under the session's retry policy with a new link; when its attempts
// are spent the inventory stops with that error and keeps the reads it got.
#pragma once

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/acquisition/station_config.hpp"
#include "tlsbim/acquisition/station_devices.hpp"

namespace tlsbim::acq {

struct InventoryOutcome {
  std::vector<TagRead> reads;
  std::optional<Error> failure;  // the inventory stopped early; `reads` holds what it got
};

class TagInventory {
 public:
  using RetryNote = std::function<void(const std::string& what, int retry, const Error& why)>;
  // `session_time` stamps each read (seconds since the session started).
  TagInventory(StationDevices& devices, Clock& clock, const StationConfig& config, RetryNote note_retry,
               std::function<double()> session_time);
  ~TagInventory();
  TagInventory(const TagInventory&) = delete;
  TagInventory& operator=(const TagInventory&) = delete;

  Status connect();                // opens the reader (otherwise the first round does)
  Result<std::string> describe();  // what the reader is, and where
  void start(std::string label);   // the rounds of one station ("station 2/5")
  InventoryOutcome finish();       // waits for rounds_min rounds, stops, hands over the reads
  std::size_t distinct_tags_now() const;

 private:
  void run_rounds(const std::string& label);
  Result<std::vector<TagRead>> one_round();
  bool done_locked() const { return stop_ && rounds_ >= config_.inventory_rounds_min; }

  StationDevices& devices_;
  Clock& clock_;
  const StationConfig& config_;
  RetryNote note_retry_;
  std::function<double()> session_time_;
  std::unique_ptr<dev::rfid::TagReader> reader_;  // used by the rounds' thread while it runs

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<TagRead> reads_;
  int rounds_ = 0;
  bool stop_ = false;
  std::optional<Error> failure_;
  ParticipantThread thread_;
};

std::size_t distinct_tags(const std::vector<TagRead>& reads);

}  // namespace tlsbim::acq

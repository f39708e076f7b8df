#include "tag_inventory.hpp"

#include <set>

#include "tlsbim/acquisition/retry.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::acq {

std::size_t distinct_tags(const std::vector<TagRead>& reads) {
  std::set<std::string> tags;
  for (const auto& r : reads) tags.insert(r.id);
  return tags.size();
}

TagInventory::TagInventory(StationDevices& devices, Clock& clock, const StationConfig& config, RetryNote note_retry,
                           std::function<double()> session_time)
    : devices_(devices), clock_(clock), config_(config), note_retry_(std::move(note_retry)), session_time_(std::move(session_time)) {}

TagInventory::~TagInventory() { (void)finish(); }

Status TagInventory::connect() {
  reader_.reset();
  auto reader = devices_.open_tag_reader();
  if (!reader) return std::move(reader).error();
  reader_ = std::move(reader).value();
  return {};
}

Result<std::string> TagInventory::describe() {
  if (!reader_) {
    if (Status s = connect(); !s) return s.error();
  }
  auto what = reader_->describe();
  if (!what) return what;
  return *what + " at " + reader_->endpoint();
}

void TagInventory::start(std::string label) {
  (void)finish();
  {
    std::lock_guard lock(mutex_);
    reads_.clear();
    rounds_ = 0;
    stop_ = false;
    failure_.reset();
  }
  thread_.start(clock_, [this, label = std::move(label)] { run_rounds(label); });
}

InventoryOutcome TagInventory::finish() {
  if (!thread_.joinable()) return {};
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  thread_.join();  // on the clock: the rounds still owed (rounds_min) may need time to pass
  std::lock_guard lock(mutex_);
  return {reads_, failure_};
}

std::size_t TagInventory::distinct_tags_now() const {
  std::lock_guard lock(mutex_);
  return distinct_tags(reads_);
}

// One inventory, its reads in the session's form. The reader is asked for antenna records,
// so a read without RSSI is a broken answer, not 0 dBm.
Result<std::vector<TagRead>> TagInventory::one_round() {
  if (!reader_) {
    if (Status s = connect(); !s) return s.error();
  }
  auto found = reader_->inventory();
  if (!found) return std::move(found).error();
  const double t = session_time_();
  for (TagRead& r : *found) {
    if (!r.rssi_dbm) {
      return dev::device_error(dev::DeviceErrc::protocol, reader_->endpoint() + ": tag " + r.id +
                                                              " reported without RSSI (antenna records off?); the round is discarded");
    }
    r.time_s = t;
  }
  return std::move(found).value();
}

void TagInventory::run_rounds(const std::string& label) {
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (done_locked()) return;
    }
    auto reads = with_retries(config_.retries, clock_, [&] { return one_round(); }, [&](int retry, const Error& why) {
      note_retry_(label + " inventory", retry, why);
      reader_.reset();  // a new link for the next try
      return Status{};
    });
    std::unique_lock lock(mutex_);
    if (!reads) {
      failure_ = std::move(reads).error();
      return;
    }
    reads_.insert(reads_.end(), reads->begin(), reads->end());
    ++rounds_;
    clock_.wait_for(lock, changed_, config_.inventory_period, [&] { return done_locked(); });
  }
}

}  // namespace tlsbim::acq

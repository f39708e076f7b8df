// One station's steps: drive -> scan || inventory -> store -> localise -> done.
#include <algorithm>

#include "station_session.hpp"
#include "tlsbim/common/log.hpp"

namespace tlsbim::acq {

Status StationSession::run_station(int index) {
  int attempts = 0;
  if (!journal_.has(Step::drive_done, index)) {
    if (progress_) progress_->set_label(label(index) + " driving");
    if (Status s = drive(index, attempts); !s) return s;
  }
  StationRecord record;
  record.index = index;
  record.T_world_scan_odometry = *journal_.find(Step::drive_done, index)->T_world_base * *config_.T_base_scanner;

  const bool need_inventory = !journal_.has(Step::inventory_done, index);
  if (need_inventory) inventory_.start(label(index));
  Status scanned;
  if (!journal_.has(Step::scan_done, index)) scanned = scan_and_store(index, record.T_world_scan_odometry);
  InventoryOutcome inventory = inventory_.finish();  // at least rounds_min rounds, then it stops
  if (!scanned) return scanned;

  const JournalEntry* scan_entry = journal_.find(Step::scan_done, index);
  record.scan_file = scan_file_name(index);
  record.points = scan_entry->count;
  record.inclination = scan_entry->inclination;
  if (need_inventory) {
    if (Status s = store_inventory(index, std::move(inventory), record); !s) return s;
  } else {
    auto reads = writer_.read_tags(index);
    if (!reads) return std::move(reads).error();
    record.tag_reads = std::move(reads).value();
  }
  record.attempts = std::max(1, attempts);
  {
    std::lock_guard lock(summary_mutex_);
    summary_.points += record.points;
    summary_.tag_reads += record.tag_reads.size();
  }
  spdlog::info("{}: {} points ({:.2f} M points/s scanning), {} tag reads ({} tags){}", label(index), record.points,
               static_cast<double>(record.points) / std::max(1e-3, last_scan_s_) / 1e6, record.tag_reads.size(),
               distinct_tags(record.tag_reads), record.failure.empty() ? "" : "; " + record.failure);
  if (Status s = writer_.put_station(std::move(record)); !s) return s;
  return journal(Step::station_done, index);
}

// The scan, its file (renamed into place), its journal line, then the base placed by it.
Status StationSession::scan_and_store(int index, const Pose& T_world_scan_prior) {
  int attempts = 0;
  auto outcome = scan(index, attempts);
  if (!outcome) return outcome.error();
  if (Status w = writer_.write_scan(index, outcome->cloud); !w) return w;
  if (Status j = journal(Step::scan_done, index, outcome->cloud.size(), scan_file_name(index), std::nullopt, outcome->inclination); !j) {
    return j;
  }
  last_scan_s_ = outcome->scanning_s + outcome->transfer_s;
  return localise(index, outcome->cloud, T_world_scan_prior);
}

// The reads a failed inventory did get are kept like any others (nothing acquired is lost);
// the station's record then says the inventory is incomplete.
Status StationSession::store_inventory(int index, InventoryOutcome inventory, StationRecord& record) {
  if (Status s = writer_.write_tags(index, inventory.reads); !s) return s;
  if (inventory.failure) {
    record.failure = "RFID inventory failed: " + inventory.failure->message;
    std::lock_guard lock(summary_mutex_);
    summary_.failures.push_back(label(index) + ": " + record.failure + " (the scan is kept)");
  } else if (Status s = journal(Step::inventory_done, index, inventory.reads.size(), tag_file_name(index)); !s) {
    return s;
  }
  record.tag_reads = std::move(inventory.reads);
  return {};
}

// The scan under the retry rule, with a new link to the unit before each retry; index -1 is
// the reference scan at the start (not journaled).
Result<ScanOutcome> StationSession::scan(int index, int& attempts) {
  const auto status_label = [&] { return label(index) + " scanning, " + std::to_string(inventory_.distinct_tags_now()) + " tags"; };
  auto outcome = with_retries(
      config_.retries, clock_,
      [&] {
        ++attempts;
        return scanner_.scan(label(index), progress_.get(), status_label);
      },
      [&](int retry, const Error& why) {
        note_retry(label(index) + " scan", retry, why);
        scanner_.drop();
        return index >= 0 ? journal(Step::retry, index, 0, "scan: " + why.message) : Status{};
      });
  if (outcome) {
    summary_.scan_seconds += outcome->scanning_s;
    summary_.transfer_seconds += outcome->transfer_s;
  }
  return outcome;
}

Status StationSession::localise(int index, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior) {
  auto T_world_base = place_base(index, cloud_scanner, T_world_scan_prior);
  if (!T_world_base) return T_world_base.error();
  if (!*T_world_base) return {};
  return journal(Step::localised, index, 0, {}, **T_world_base);
}

// Places the base by its scan and continues odometry from there; nullopt when the scan
// matches nothing placed (or there is no localiser).
Result<std::optional<Pose>> StationSession::place_base(int index, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior) {
  if (!config_.localise || !options_.localise) return std::optional<Pose>();
  const Clock::time_point t0 = clock_.now();
  const std::optional<Pose> T_world_scan = options_.localise(index, cloud_scanner, T_world_scan_prior);
  summary_.localise_seconds += clock_.seconds_since(t0);
  if (!T_world_scan || !tracker_.base()) return std::optional<Pose>();
  // The base moves in the plane: keep x, y and yaw of the placement, the height of the prior.
  const Pose T_world_base_placed = *T_world_scan * config_.T_base_scanner->inverse();
  const Pose T_world_base_prior = T_world_scan_prior * config_.T_base_scanner->inverse();
  const Pose T_world_base = pose_from_xyz_yaw(T_world_base_placed.translation().x(), T_world_base_placed.translation().y(),
                                              T_world_base_prior.translation().z(), yaw_of(T_world_base_placed));
  if (Status w = tracker_.place(T_world_base); !w) return w.error();
  const Eigen::Vector3d moved = T_world_base.translation() - T_world_base_prior.translation();
  spdlog::debug("{}: placed by its scan, {:.3f} m from odometry", label(index), moved.head<2>().norm());
  return std::optional<Pose>(T_world_base);
}

}  // namespace tlsbim::acq

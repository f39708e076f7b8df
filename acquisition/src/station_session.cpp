#include "station_session.hpp"

#include <cmath>

#include "tlsbim/common/log.hpp"

namespace tlsbim::acq {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

std::string station_label(int index, std::size_t n) {
  return index < 0 ? std::string("start") : "station " + std::to_string(index + 1) + "/" + std::to_string(n);
}

StationSession::StationSession(const StationConfig& config, const fs::path& dir, const ScanSessionOptions& options,
                               StationDevices& devices, Clock& clock, SessionWriter& writer, Journal& journal, double epoch_s)
    : config_(config), options_(options), clock_(clock), writer_(writer), journal_(journal), epoch_s_(epoch_s),
      tracker_(devices, clock, dir / "robot_pose.json"), scanner_(devices, clock, config),
      inventory_(
          devices, clock, config, [this](const std::string& what, int retry, const Error& why) { note_retry(what, retry, why); },
          [this] { return session_time_s(); }) {}

milliseconds StationSession::scaled(milliseconds base_time) const {
  return milliseconds(static_cast<long>(std::ceil(static_cast<double>(base_time.count()) / config_.robot.time_scale)));
}

Status StationSession::journal(Step step, int station, std::size_t count, std::string detail, std::optional<Pose> T,
                               std::optional<Inclination> inclination) {
  JournalEntry e;
  e.inclination = inclination;
  e.step = step;
  e.station = station;
  e.time_s = session_time_s();
  e.count = count;
  e.detail = std::move(detail);
  e.T_world_base = T;
  if (Status s = journal_.append(e); !s) return s;
  if (options_.on_step) options_.on_step(e);
  return {};
}

void StationSession::note_retry(const std::string& what, int retry, const Error& why) {
  const std::string line =
      what + " (attempt " + std::to_string(retry + 1) + "/" + std::to_string(config_.retries.attempts) + "): " + why.message;
  spdlog::warn("retrying {}", line);
  std::lock_guard lock(summary_mutex_);
  summary_.retries.push_back(line);
}

Result<ScanSessionSummary> StationSession::run() {
  const Clock::time_point t0 = clock_.now();
  summary_.stations = config_.plan.size();
  // Where the base is: the last anchor of an interrupted run, or the configured start.
  if (!options_.resume || !tracker_.resume_from_file()) {
    const Eigen::Vector3d start = config_.start.value_or(Eigen::Vector3d::Zero());
    tracker_.start_at(pose_from_xyz_yaw(start.x(), start.y(), 0.0, deg_to_rad(start.z())));
  }
  const auto unix_ms = static_cast<std::size_t>(std::llround(clock_.unix_seconds() * 1000.0));
  if (Status s = journal(Step::session_started, -1, unix_ms, options_.resume ? "resume" : "new"); !s) return s.error();
  if (Status s = connect_devices(); !s) return s.error();
  tracker_.start_keeper();
  reference_scan();
  Status stations = run_stations();
  tracker_.stop_keeper();
  if (dev::MobileBase* base = tracker_.base()) (void)base->stop();
  if (!stations) return stations.error();
  if (Status s = finish(); !s) return s.error();
  summary_.seconds = clock_.seconds_since(t0);
  return summary_;
}

// The base must be there (a session without it cannot move); the scanner and the reader are
// named in the session when they answer, and otherwise connected again at their first step.
Status StationSession::connect_devices() {
  if (Status s = start_base(); !s) return s;
  std::vector<std::pair<std::string, std::string>> devices;
  devices.emplace_back("robot", "AgileX V2 base on " + tracker_.base()->endpoint());
  if (auto tls = scanner_.describe()) {
    devices.emplace_back("tls", *tls);
  } else {
    spdlog::warn("TLS: {} (will retry at the first scan)", tls.error().message);
  }
  if (auto rfid = inventory_.describe()) {
    devices.emplace_back("rfid", *rfid);
  } else {
    spdlog::warn("RFID: {} (will retry at the first inventory)", rfid.error().message);
  }
  return writer_.set_devices(devices);
}

Status StationSession::start_base() {
  return with_retries(config_.retries, clock_, [&] { return tracker_.connect(milliseconds(2000)); },
                      [&](int retry, const Error& why) {
                        note_retry("robot connect", retry, why);
                        return Status{};
                      });
}

// A reference scan where the base starts, the one pose it knows without odometry: the
// stations are then placed in the plan frame itself, not in the first leg's drifted one.
void StationSession::reference_scan() {
  if (options_.resume || !config_.localise || !options_.localise || !config_.start) return;
  int attempts = 0;
  auto outcome = scan(-1, attempts);
  if (!outcome) {
    spdlog::warn("no reference scan at the start pose ({}); stations are placed from the first one", outcome.error().message);
    return;
  }
  (void)options_.localise(-1, outcome->cloud, tracker_.T_world_base_now() * *config_.T_base_scanner);
}

Status StationSession::run_stations() {
  ProgressOptions po;
  po.quiet = options_.quiet;
  po.unit = "points";
  for (std::size_t k = 0; k < config_.plan.size(); ++k) {
    const int index = static_cast<int>(k);
    if (journal_.has(Step::station_done, index) || journal_.has(Step::station_failed, index)) {
      ++summary_.already_done;
      continue;
    }
    progress_ = std::make_unique<ProgressReporter>(label(index), 0, po);  // the scan sets its total
    Status s = run_station(index);
    progress_->finish();
    progress_.reset();
    if (s) {
      ++summary_.done;
      continue;
    }
    const FailureClass c = failure_class(s.error());
    if (c == FailureClass::fail_session) {
      spdlog::error("{}: {}; the session stops ({} done, nothing finished is lost)", label(index), s.error().message, summary_.done);
      return s;
    }
    if (Status r = record_failed_station(index, s.error()); !r) return r;
  }
  return {};
}

Status StationSession::record_failed_station(int index, const Error& why) {
  ++summary_.failed;
  {
    std::lock_guard lock(summary_mutex_);
    summary_.failures.push_back(label(index) + ": " + why.message);
  }
  spdlog::error("{} failed: {}; the session goes on", label(index), why.message);
  StationRecord failed;
  failed.index = index;
  failed.status = "failed";
  failed.failure = why.message;
  failed.attempts = config_.retries.attempts;
  failed.T_world_scan_odometry = tracker_.T_world_base_now() * *config_.T_base_scanner;
  if (Status w = writer_.put_station(failed); !w) return w;
  return journal(Step::station_failed, index, 0, why.message);
}

Status StationSession::finish() {
  if (Status s = journal(Step::session_done, -1, summary_.done); !s) return s;
  std::vector<TagRead> all;
  for (const auto& st : writer_.manifest().stations) all.insert(all.end(), st.tag_reads.begin(), st.tag_reads.end());
  summary_.distinct_tags = distinct_tags(all);
  return {};
}

}  // namespace tlsbim::acq

#include "station_scanner.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>

#include "tlsbim/common/log.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::acq {
namespace {

using std::chrono::milliseconds;

// What the watching link saw of one scan.
struct ScanWatch {
  std::atomic<bool> downloaded{false};
  std::atomic<bool> timed_out{false};
  std::atomic<double> scan_end_s{-1.0};  // when the unit left `scanning`, from the start
  std::mutex mutex;
  std::condition_variable changed;  // downloaded
};

}  // namespace

std::size_t expected_points(const ScannerProgram& p) {
  const double rows = std::round(360.0 / std::max(p.horizontal_step_deg, 1e-3));
  const double per_row = std::floor((p.vertical_fov_max_deg - p.vertical_fov_min_deg) / std::max(p.vertical_step_deg, 1e-3) + 1e-9) + 1.0;
  return static_cast<std::size_t>(std::max(0.0, rows * per_row));
}

std::string seconds_text(std::chrono::milliseconds t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g s", static_cast<double>(t.count()) / 1000.0);
  return buf;
}

std::string StationScanner::where() const { return "TLS " + config_.tls.host + ":" + std::to_string(config_.tls.modbus_port); }

Status StationScanner::connect() {
  unit_.reset();
  auto unit = devices_.open_scanner();
  if (!unit) return std::move(unit).error();
  unit_ = std::move(unit).value();
  return {};
}

Result<std::string> StationScanner::describe() {
  if (!unit_) {
    if (Status s = connect(); !s) return s.error();
  }
  auto id = unit_->identify();
  if (!id) return std::move(id).error();
  return id->vendor + " " + id->model + " s/n " + id->serial + " fw " + std::to_string(id->firmware_major) + "." +
         std::to_string(id->firmware_minor) + "." + std::to_string(id->firmware_patch) + " at " + config_.tls.host + ":" +
         std::to_string(config_.tls.modbus_port);
}

Result<ScanOutcome> StationScanner::scan(const std::string& label, ProgressReporter* progress,
                                         const std::function<std::string()>& status_label) {
  if (!unit_) {
    if (Status s = connect(); !s) return s.error();
  }
  dev::tls::TlsUnit& unit = *unit_;
  if (auto st = unit.state(); st && st.value() == dev::tls::TlsState::scanning) (void)unit.abort();  // a scan left by a lost link
  if (Status s = unit.set_program(*config_.scanner); !s) return s.error();
  auto id = unit.start_scan();
  if (!id) return std::move(id).error();
  const Clock::time_point t0 = clock_.now();
  if (progress) {
    progress->set_total(expected_points(*config_.scanner));
    progress->restart_clock();  // the bar's rate is the scan's, as in the station's log line
  }
  // The unit streams blocks as its rows complete, so the download runs during the scan. The
  // second link watches meanwhile (the driver serves one caller at a time); without it there
  // is only no progress display and no scan timeout beyond the stream's own.
  ScanWatch watch;
  ParticipantThread watcher(clock_, [&] {
    auto link = devices_.open_scanner();
    while (!watch.downloaded.load()) {
      if (link) {
        if (!watch.timed_out.load() && clock_.now() - t0 > config_.timeouts.scan) {
          watch.timed_out = true;
          (void)link.value()->abort();  // ends the stream: the download returns
        }
        if (auto st = link.value()->status()) {
          if (st->state != dev::tls::TlsState::scanning && watch.scan_end_s.load() < 0.0) watch.scan_end_s = clock_.seconds_since(t0);
          if (progress) progress->set_done(st->point_count);
        }
      }
      if (progress) progress->set_label(status_label());
      std::unique_lock lock(watch.mutex);  // the unit's registers, polled; done once downloaded
      clock_.wait_for(lock, watch.changed, milliseconds(50), [&] { return watch.downloaded.load(); });
    }
  });
  auto cloud = unit.download(id.value());
  const double total_s = clock_.seconds_since(t0);
  {
    std::lock_guard lock(watch.mutex);
    watch.downloaded = true;
  }
  watch.changed.notify_all();
  watcher.join();
  if (watch.timed_out.load()) {
    return dev::device_error(dev::DeviceErrc::timeout, where() + ": scan " + std::to_string(id.value()) + " not finished within " +
                                                          seconds_text(config_.timeouts.scan) + "; aborted");
  }
  if (!cloud) return std::move(cloud).error();
  if (Status s = verify(id.value(), *cloud); !s) return s.error();
  auto inclination = read_inclination(label);
  if (!inclination) return std::move(inclination).error();
  if (progress) {
    progress->set_total(cloud->size());
    progress->set_done(cloud->size());
  }
  const double scanning_s = watch.scan_end_s.load() >= 0.0 ? std::min(watch.scan_end_s.load(), total_s) : total_s;
  return ScanOutcome{std::move(cloud).value(), *inclination, scanning_s, total_s - scanning_s};
}

Status StationScanner::verify(std::uint16_t scan_id, const PointCloud& cloud) {
  auto status = unit_->status();
  if (!status) return std::move(status).error();
  const std::string scan = where() + ": scan " + std::to_string(scan_id);
  if (status->state == dev::tls::TlsState::error) {
    return dev::device_error(dev::DeviceErrc::device_fault, scan + " failed: " + std::string(dev::tls::error_code_name(status->error_code)));
  }
  if (cloud.size() != status->point_count) {
    return dev::device_error(dev::DeviceErrc::protocol, scan + " downloaded " + std::to_string(cloud.size()) + " points, the unit reported " +
                                                           std::to_string(status->point_count));
  }
  return {};
}

// The head's tilt as its compensator read it for this scan (registration levels with it).
Result<std::optional<Inclination>> StationScanner::read_inclination(const std::string& label) {
  auto compensator = unit_->compensator();
  if (!compensator) return std::move(compensator).error();
  if (compensator->state == dev::tls::CompensatorState::valid) return std::optional<Inclination>(Inclination{compensator->x_rad, compensator->y_rad});
  if (compensator->state == dev::tls::CompensatorState::out_of_range) {
    spdlog::warn("{}: the TLS compensator is out of its range (the head is tilted too far); registration will level the scan from "
                 "its floor and ceiling, or refuse it", label);
  }
  return std::optional<Inclination>();
}

}  // namespace tlsbim::acq

#include "tlsbim/acquisition/scan_session.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>

#include "tlsbim/acquisition/odometry_anchor.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/progress.hpp"
#include "tlsbim/devices/can/socket_can_channel.hpp"
#include "tlsbim/devices/can/virtual_can_channel.hpp"
#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/rfid/rfid_reader.hpp"
#include "tlsbim/devices/rfid/serial_transport.hpp"
#include "tlsbim/devices/rfid/tcp_transport.hpp"
#include "tlsbim/devices/rfid/usb_transport.hpp"
#include "tlsbim/devices/robot/robot_base.hpp"
#include "tlsbim/devices/tls/tls_unit.hpp"

namespace tlsbim::acq {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
constexpr double kBackOffM = 0.3;  // after an obstructed drive, the base backs off this far before it scans

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string seconds_text(milliseconds t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g s", static_cast<double>(t.count()) / 1000.0);
  return buf;
}

std::string station_label(int index, std::size_t n) {
  return index < 0 ? std::string("start") : "station " + std::to_string(index + 1) + "/" + std::to_string(n);
}

Pose goal_pose(const Eigen::Vector3d& station, const Pose& T_world_base_now) {
  double yaw = deg_to_rad(station.z());
  if (!std::isfinite(station.z())) {  // heading of arrival
    const Eigen::Vector2d d = station.head<2>() - T_world_base_now.translation().head<2>();
    yaw = d.norm() > 0.05 ? std::atan2(d.y(), d.x()) : yaw_of(T_world_base_now);
  }
  return pose_from_xyz_yaw(station.x(), station.y(), T_world_base_now.translation().z(), yaw);
}

std::size_t distinct_tags(const std::vector<TagRead>& reads) {
  std::set<std::string> tags;
  for (const auto& r : reads) tags.insert(r.tag);
  return tags.size();
}

bool is_estop(const dev::RobotBaseState& s) { return s.system.vehicle_state == dev::agx::VehicleState::estop; }

class Session {
 public:
  Session(const StationConfig& config, const fs::path& dir, const ScanSessionOptions& options, SessionWriter& writer, Journal& journal,
          double epoch_s)
      : config_(config), dir_(dir), options_(options), writer_(writer), journal_(journal), epoch_s_(epoch_s),
        anchor_file_(dir / "robot_pose.json") {}
  ~Session() { stop_keeper(); }

  Result<ScanSessionSummary> run();

 private:
  // -- devices ------------------------------------------------------------------------------
  Status connect_robot();
  Status connect_rfid();
  Status connect_tls();
  void drop_robot();
  Pose T_world_base_now() const;

  // -- steps ---------------------------------------------------------------------------------
  Status run_station(int index);
  Status drive(int index, int& attempts);
  Status drive_once(int index);
  Status pause_for_estop(int index);
  Result<PointCloud> scan_once(int index);
  // scan_once with the retry policy: reconnects the unit between tries; index -1: the start.
  Result<PointCloud> scan_with_retries(int index, int& attempts);
  void inventory_loop(int index);

  Status journal(Step step, int station, std::size_t count = 0, std::string detail = {}, std::optional<Pose> T = {},
                 std::optional<Inclination> inclination = {});
  Status localise(int index, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior);
  Result<std::optional<Pose>> place_base(int index, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior);
  Result<bool> recover_from_obstruction(int index);
  void note_retry(const std::string& what, int attempt, const Error& why);
  milliseconds backoff(int attempt) const;
  double now_s() const;
  milliseconds scaled(milliseconds sim) const {
    return milliseconds(static_cast<long>(std::ceil(static_cast<double>(sim.count()) / config_.robot.time_scale)));
  }
  void start_keeper();
  void stop_keeper();

  const StationConfig& config_;
  fs::path dir_;
  const ScanSessionOptions& options_;
  SessionWriter& writer_;
  Journal& journal_;
  double epoch_s_;
  ScanSessionSummary summary_;
  std::mutex summary_mutex_;

  // Robot, guarded by robot_mutex_ (the keeper thread reads it).
  mutable std::mutex robot_mutex_;
  std::unique_ptr<dev::CanChannel> can_;
  std::unique_ptr<dev::RobotBase> robot_;
  Pose T_world_odom_ = Pose::Identity();
  OdometryAnchor anchor_;
  bool anchor_has_travel_ = false;  // anchor_.odometer is the base's (not a default)
  AnchorFile anchor_file_;
  std::thread keeper_;
  std::atomic<bool> keeper_stop_{false};

  std::unique_ptr<dev::rfid::RfidTransport> rfid_link_;
  std::unique_ptr<dev::rfid::RfidReader> reader_;
  std::unique_ptr<dev::tls::TlsUnit> tls_;
  std::optional<Inclination> last_inclination_;  // of the last scan_once

  // Inventory of the current station, filled by its thread.
  std::mutex inventory_mutex_;
  std::condition_variable inventory_changed_;
  std::vector<TagRead> station_reads_;
  int inventory_rounds_ = 0;
  bool inventory_stop_ = false;
  std::optional<Error> inventory_error_;

  std::unique_ptr<ProgressReporter> progress_;
  double last_scan_seconds_ = 0.0;  // scan and transfer of the latest scan
};

double Session::now_s() const {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() - epoch_s_;
}

milliseconds Session::backoff(int attempt) const {
  return config_.retries.backoff.delay(attempt);
}

Status Session::journal(Step step, int station, std::size_t count, std::string detail, std::optional<Pose> T,
                        std::optional<Inclination> inclination) {
  JournalEntry e;
  e.inclination = inclination;
  e.step = step;
  e.station = station;
  e.time_s = now_s();
  e.count = count;
  e.detail = std::move(detail);
  e.T_world_base = T;
  if (Status s = journal_.append(e); !s) return s;
  if (options_.on_step) options_.on_step(e);
  return {};
}

void Session::note_retry(const std::string& what, int attempt, const Error& why) {
  const std::string line = what + " (attempt " + std::to_string(attempt + 1) + "/" + std::to_string(config_.retries.attempts) +
                           "): " + why.message;
  spdlog::warn("retrying {}", line);
  std::lock_guard lock(summary_mutex_);
  summary_.retries.push_back(line);
}

Status Session::localise(int index, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior) {
  auto T_world_base = place_base(index, cloud_scanner, T_world_scan_prior);
  if (!T_world_base) return T_world_base.error();
  if (!*T_world_base) return {};
  return journal(Step::localised, index, 0, {}, **T_world_base);
}

// Places the base by its scan and continues odometry from there; nullopt when the scan
// matches nothing placed (or there is no localiser).
Result<std::optional<Pose>> Session::place_base(int index, const PointCloud& cloud_scanner, const Pose& T_world_scan_prior) {
  if (!config_.localise || !options_.localise) return std::optional<Pose>();
  const auto t0 = Clock::now();
  const std::optional<Pose> T_world_scan = options_.localise(index, cloud_scanner, T_world_scan_prior);
  summary_.localise_seconds += seconds_since(t0);
  if (!T_world_scan) return std::optional<Pose>();
  // The base moves in the plane: keep x, y and yaw of the placement, the height of the prior.
  const Pose T_world_base_placed = *T_world_scan * config_.T_base_scanner->inverse();
  const Pose T_world_base_prior = T_world_scan_prior * config_.T_base_scanner->inverse();
  const Pose T_world_base = pose_from_xyz_yaw(T_world_base_placed.translation().x(), T_world_base_placed.translation().y(),
                                              T_world_base_prior.translation().z(), yaw_of(T_world_base_placed));
  {
    // The base stands where it scanned: its odometry now continues from the placed pose.
    std::lock_guard lock(robot_mutex_);
    if (!robot_) return std::optional<Pose>();
    const dev::RobotBaseState s = robot_->state();
    if (!s.odometer) return std::optional<Pose>();
    T_world_odom_ = T_world_base * s.T_odom_base.inverse();
    anchor_ = {T_world_base, *s.odometer};
    if (Status w = anchor_file_.write(anchor_); !w) return w.error();
  }
  const Eigen::Vector3d moved = T_world_base.translation() - T_world_base_prior.translation();
  spdlog::debug("{}: placed by its scan, {:.3f} m from odometry", station_label(index, config_.plan.size()), moved.head<2>().norm());
  return std::optional<Pose>(T_world_base);
}

// After an obstructed drive: back off from the obstacle, scan where the base stands and place
// it by that scan (odometry drifts most on long legs: 1 deg/m of heading is 0.45 m sideways
// after 7 m), so that the retried leg starts from where the base really is. The scan is only
// for the placement; nothing is stored. True when the base was placed again.
Result<bool> Session::recover_from_obstruction(int index) {
  dev::RobotBase& robot = *robot_;
  const Pose T_odom_base = robot.state().T_odom_base;
  const Pose T_odom_back = T_odom_base * pose_from_xyz_yaw(-kBackOffM, 0.0, 0.0, 0.0);
  if (Status s = robot.drive_to(T_odom_back.translation().x(), T_odom_back.translation().y(), yaw_of(T_odom_base)); !s) return s.error();
  if (Status s = robot.wait_until_reached(config_.timeouts.drive); !s) {
    (void)robot.stop();
    return s.error();
  }
  auto cloud = scan_once(index);
  if (!cloud) return std::move(cloud).error();
  const Pose T_world_scan_prior = T_world_base_now() * *config_.T_base_scanner;
  auto placed = place_base(index, *cloud, T_world_scan_prior);
  if (!placed) return placed.error();
  return placed->has_value();
}

// ---------------------------------------------------------------------------------------------
// Devices

Status Session::connect_robot() {
  std::unique_ptr<dev::CanChannel> channel;
  if (!config_.robot.can_bus.empty()) {
    auto c = dev::VirtualCanChannel::connect(config_.robot.can_bus);
    if (!c) return std::move(c).error();
    channel = std::move(c).value();
  } else {
    dev::SocketCanConfig sc;
    sc.interface = config_.robot.can_interface;
    auto c = dev::SocketCanChannel::open(sc);
    if (!c) return std::move(c).error();
    channel = std::move(c).value();
  }
  dev::RobotBaseConfig rc;
  rc.time_scale = config_.robot.time_scale;
  rc.max_linear_speed = config_.max_linear_speed;
  rc.max_angular_speed = config_.max_angular_speed;
  auto robot = std::make_unique<dev::RobotBase>(*channel, rc);
  if (Status s = robot->enable(); !s) return s;
  if (robot->state().system.error_code != 0) {
    // After a crash of the previous run the base's watchdog has fired (0x0200): clear it.
    if (Status s = robot->clear_errors(); !s) return s;
  }
  if (!robot->wait_for_state([](const dev::RobotBaseState& s) { return s.odometer.has_value(); }, milliseconds(2000))) {
    return dev::device_error(dev::DeviceErrc::timeout, channel->name() + ": no odometry (0x311) from the base within 2 s");
  }
  const dev::RobotBaseState s = robot->state();
  std::lock_guard lock(robot_mutex_);
  // The base's wheel travel is cumulative, so the travel since the anchor places the new
  // driver's odometry frame in the world; the first connection of a session adopts it.
  const Pose T_world_base = anchor_has_travel_ ? advance(anchor_, *s.odometer, rc.track_width) : anchor_.T_world_base;
  T_world_odom_ = T_world_base * s.T_odom_base.inverse();
  anchor_ = {T_world_base, *s.odometer};
  anchor_has_travel_ = true;
  can_ = std::move(channel);
  robot_ = std::move(robot);
  return {};
}

void Session::drop_robot() {
  std::lock_guard lock(robot_mutex_);
  robot_.reset();
  can_.reset();
}

Pose Session::T_world_base_now() const {
  std::lock_guard lock(robot_mutex_);
  if (!robot_) return anchor_.T_world_base;
  return T_world_odom_ * robot_->state().T_odom_base;
}

void Session::start_keeper() {
  keeper_stop_ = false;
  keeper_ = std::thread([this] {
    std::optional<dev::agx::Odometry> last;
    while (!keeper_stop_.load()) {
      {
        std::lock_guard lock(robot_mutex_);
        if (robot_ && anchor_has_travel_) {
          const dev::RobotBaseState s = robot_->state();
          if (s.odometer && (!last || last->left_mm != s.odometer->left_mm || last->right_mm != s.odometer->right_mm)) {
            anchor_ = {T_world_odom_ * s.T_odom_base, *s.odometer};
            if (Status w = anchor_file_.write(anchor_); !w) spdlog::warn("{}", w.error().message);
            last = s.odometer;
          }
        }
      }
      std::this_thread::sleep_for(milliseconds(10));  // the base reports odometry at 50 Hz
    }
  });
}

void Session::stop_keeper() {
  keeper_stop_ = true;
  if (keeper_.joinable()) keeper_.join();
}

Status Session::connect_rfid() {
  reader_.reset();
  rfid_link_.reset();
  if (!config_.rfid.serial.empty()) {
    dev::rfid::SerialConfig sc;
    sc.path = config_.rfid.serial;
    sc.baud = config_.rfid.baud;
    auto t = dev::rfid::SerialTransport::open(sc);
    if (!t) return std::move(t).error();
    rfid_link_ = std::move(t).value();
  } else if (config_.rfid.tcp_port != 0) {
    dev::rfid::TcpConfig tc;
    tc.host = config_.rfid.tcp_host;
    tc.port = config_.rfid.tcp_port;
    auto t = dev::rfid::TcpTransport::connect(tc);
    if (!t) return std::move(t).error();
    rfid_link_ = std::move(t).value();
  } else {
    auto t = dev::rfid::UsbTransport::open({});
    if (!t) return std::move(t).error();
    rfid_link_ = std::move(t).value();
  }
  reader_ = std::make_unique<dev::rfid::RfidReader>(*rfid_link_);
  return {};
}

Status Session::connect_tls() {
  tls_.reset();
  auto unit = dev::tls::TlsUnit::connect(config_.tls.host, config_.tls.modbus_port);
  if (!unit) return std::move(unit).error();
  tls_ = std::move(unit).value();
  return {};
}

// ---------------------------------------------------------------------------------------------
// Drive

Status Session::pause_for_estop(int index) {
  const auto t0 = Clock::now();
  const std::string why = station_label(index, config_.plan.size()) + ": emergency stop engaged";
  spdlog::warn("{}: session paused; release the e-stop to continue (waiting up to {})", why, seconds_text(config_.timeouts.estop_wait));
  if (Status s = journal(Step::paused, index, 0, why); !s) return s;
  dev::RobotBase* robot = robot_.get();  // replaced only by this thread
  const bool released =
      robot && robot->wait_for_state([](const dev::RobotBaseState& s) { return s.has_system_state && !is_estop(s); }, config_.timeouts.estop_wait);
  if (released) {
    if (Status s = robot->clear_errors(); !s) return s;
    if (Status s = robot->enable(); !s) return s;
  }
  const double paused = seconds_since(t0);
  {
    std::lock_guard lock(summary_mutex_);
    char buf[64];
    std::snprintf(buf, sizeof buf, ", paused %.1f s", paused);
    summary_.pauses.push_back(why + buf + (released ? "" : " (not released)"));
  }
  if (!released) {
    return dev::device_error(dev::DeviceErrc::device_fault, why + " and not released within " + seconds_text(config_.timeouts.estop_wait));
  }
  spdlog::info("{}: e-stop released after {:.1f} s, session continues", station_label(index, config_.plan.size()), paused);
  return journal(Step::resumed, index);
}

Status Session::drive_once(int index) {
  if (!robot_) {
    if (Status s = connect_robot(); !s) return s;
  }
  dev::RobotBase& robot = *robot_;
  if (is_estop(robot.state())) {
    if (Status s = pause_for_estop(index); !s) return s;
  }
  if (robot.state().system.error_code != 0) {
    if (Status s = robot.clear_errors(); !s) return s;
  }
  const Pose T_world_goal = goal_pose(config_.plan[static_cast<std::size_t>(index)], T_world_base_now());
  Pose T_odom_goal;
  {
    std::lock_guard lock(robot_mutex_);
    T_odom_goal = T_world_odom_.inverse() * T_world_goal;
  }
  if (Status s = robot.drive_to(T_odom_goal.translation().x(), T_odom_goal.translation().y(), yaw_of(T_odom_goal)); !s) return s;
  if (Status s = robot.wait_until_reached(config_.timeouts.drive)  /* base time: the driver scales it */; !s) {
    (void)robot.stop();
    if (is_estop(robot.state())) {
      if (Status p = pause_for_estop(index); !p) return p;
      return drive_once(index);  // an e-stop is a pause, not a failed try
    }
    return s;
  }
  // Still: no motion reported for the settle time, so that the scan is not smeared.
  const milliseconds settle = scaled(config_.timeouts.settle);
  std::optional<Clock::time_point> still_since;
  const bool still = robot.wait_for_state(
      [&](const dev::RobotBaseState& s) {
        const bool moving = std::abs(s.motion.linear_mps) > 0.002 || std::abs(s.motion.angular_radps) > 0.002;
        if (moving) {
          still_since.reset();
          return false;
        }
        if (!still_since) still_since = Clock::now();
        return Clock::now() - *still_since >= settle;
      },
      settle * 10 + milliseconds(1000));
  if (!still) return dev::device_error(dev::DeviceErrc::timeout, robot_->state().frames ? "the base does not come to rest at the station" : "no feedback from the base");
  return robot.health();
}

Status Session::drive(int index, int& attempts) {
  bool recovered = false;  // one recovery from an obstruction per station
  for (int attempt = 0;; ++attempt) {
    ++attempts;
    const auto t0 = Clock::now();
    Status s = drive_once(index);
    summary_.drive_seconds += seconds_since(t0);
    if (s) return journal(Step::drive_done, index, 0, {}, T_world_base_now());
    if (s.error().code == dev::DeviceErrc::obstructed) {
      // The same straight leg from the same believed pose would meet the same obstacle: only
      // once the base has been placed again by a scan is the leg worth driving again.
      if (recovered) return s;
      recovered = true;
      auto placed = recover_from_obstruction(index);
      const std::string why = placed ? (*placed ? "placed again by a scan" : "its scan matched nothing placed") : placed.error().message;
      spdlog::warn("{} drive: {}; backed off {:.1f} m, {}", station_label(index, config_.plan.size()), s.error().message, kBackOffM, why);
      if (!placed || !*placed) return s;
      if (Status j = journal(Step::retry, index, 0, "drive: " + s.error().message + "; " + why); !j) return j;
      continue;
    }
    if (attempt + 1 >= config_.retries.attempts) return s;
    note_retry(station_label(index, config_.plan.size()) + " drive", attempt + 1, s.error());
    if (Status j = journal(Step::retry, index, 0, "drive: " + s.error().message); !j) return j;
    if (s.error().code == dev::DeviceErrc::disconnected || s.error().code == dev::DeviceErrc::io) {
      drop_robot();  // a new link and driver; the anchor carries the pose across
    }
    // Error bits (e.g. the 0x0200 command watchdog after a stall) are cleared by drive_once.
    std::this_thread::sleep_for(backoff(attempt + 1));
  }
}

// ---------------------------------------------------------------------------------------------
// Scan and inventory

// Rays of a program, the most points its scan can hold (docs/tls-simulator.md: a row per
// horizontal step through 360 deg, the vertical field of view swept with both ends included).
static std::size_t expected_points(const ScannerProgram& p) {
  const double rows = std::round(360.0 / std::max(p.horizontal_step_deg, 1e-3));
  const double per_row = std::floor((p.vertical_fov_max_deg - p.vertical_fov_min_deg) / std::max(p.vertical_step_deg, 1e-3) + 1e-9) + 1.0;
  return static_cast<std::size_t>(std::max(0.0, rows * per_row));
}

Result<PointCloud> Session::scan_once(int index) {
  if (!tls_) {
    if (Status s = connect_tls(); !s) return s.error();
  }
  dev::tls::TlsUnit& tls = *tls_;
  if (auto st = tls.state(); st && st.value() == dev::tls::TlsState::scanning) (void)tls.abort();  // a scan left by a lost link
  const ScannerProgram& p = *config_.scanner;
  if (Status s = tls.set_program({p.horizontal_step_deg, p.vertical_step_deg, p.vertical_fov_min_deg, p.vertical_fov_max_deg, p.max_range});
      !s) {
    return s.error();
  }
  auto id = tls.start_scan();
  if (!id) return std::move(id).error();
  const auto t0 = Clock::now();
  if (progress_) {
    progress_->set_total(expected_points(p));
    progress_->restart_clock();  // the bar's rate is the scan's, as in the station's log line
  }

  // The unit streams blocks as its rows complete, so the download runs during the scan. A
  // second Modbus connection watches the point count for the operator meanwhile (the driver
  // serves one caller at a time); without it there is only no progress display.
  std::atomic<bool> downloaded{false};
  std::atomic<bool> timed_out{false};
  std::atomic<double> scan_end_s{-1.0};
  std::thread monitor([&] {
    auto watcher = dev::tls::TlsUnit::connect(config_.tls.host, config_.tls.modbus_port);
    while (!downloaded.load()) {
      if (watcher) {
        if (!timed_out.load() && Clock::now() - t0 > config_.timeouts.scan) {
          timed_out = true;
          (void)watcher.value()->abort();  // ends the stream: the download returns
        }
        if (auto st = watcher.value()->status()) {
          if (st->state != dev::tls::TlsState::scanning && scan_end_s.load() < 0.0) scan_end_s = seconds_since(t0);
          if (progress_) progress_->set_done(st->point_count);
        }
      }
      if (progress_) {
        std::size_t tags = 0;
        {
          std::lock_guard lock(inventory_mutex_);
          tags = distinct_tags(station_reads_);
        }
        progress_->set_label(station_label(index, config_.plan.size()) + " scanning, " + std::to_string(tags) + " tags");
      }
      std::this_thread::sleep_for(milliseconds(50));  // the unit's registers, polled
    }
  });
  auto cloud = tls.download(id.value());
  const double total_s = seconds_since(t0);
  downloaded = true;
  monitor.join();
  const double scanning_s = scan_end_s.load() >= 0.0 ? std::min(scan_end_s.load(), total_s) : total_s;
  summary_.scan_seconds += scanning_s;
  summary_.transfer_seconds += total_s - scanning_s;  // the part of the download after the last row
  if (timed_out.load()) {
    return dev::device_error(dev::DeviceErrc::timeout, "TLS " + config_.tls.host + ":" + std::to_string(config_.tls.modbus_port) +
                                                          ": scan " + std::to_string(id.value()) + " not finished within " +
                                                          seconds_text(config_.timeouts.scan) + "; aborted");
  }
  if (!cloud) return std::move(cloud).error();
  last_scan_seconds_ = total_s;
  if (progress_) {
    progress_->set_total(cloud->size());
    progress_->set_done(cloud->size());
  }
  auto status = tls.status();
  if (!status) return std::move(status).error();
  if (status->state == dev::tls::TlsState::error) {
    return dev::device_error(dev::DeviceErrc::device_fault, "TLS: scan " + std::to_string(id.value()) + " failed: " +
                                                               std::string(dev::tls::error_code_name(status->error_code)));
  }
  if (cloud->size() != status->point_count) {
    return dev::device_error(dev::DeviceErrc::protocol, "TLS: scan " + std::to_string(id.value()) + " downloaded " +
                                                           std::to_string(cloud->size()) + " points, the unit reported " +
                                                           std::to_string(status->point_count));
  }
  // The head's tilt as its compensator read it for this scan (registration levels with it).
  last_inclination_.reset();
  auto compensator = tls.compensator();
  if (!compensator) return std::move(compensator).error();
  if (compensator->state == dev::tls::CompensatorState::valid) {
    last_inclination_ = Inclination{compensator->x_rad, compensator->y_rad};
  } else if (compensator->state == dev::tls::CompensatorState::out_of_range) {
    spdlog::warn("{}: the TLS compensator is out of its range (the head is tilted too far); registration will level the scan from "
                 "its floor and ceiling, or refuse it", station_label(index, config_.plan.size()));
  }
  return cloud;
}

Result<PointCloud> Session::scan_with_retries(int index, int& attempts) {
  const std::string label = station_label(index, config_.plan.size());
  for (int attempt = 0;; ++attempt) {
    ++attempts;
    if (progress_) progress_->set_label(label + " scanning");
    auto cloud = scan_once(index);
    if (cloud || attempt + 1 >= config_.retries.attempts) return cloud;
    note_retry(label + " scan", attempt + 1, cloud.error());
    if (index >= 0) {
      if (Status j = journal(Step::retry, index, 0, "scan: " + cloud.error().message); !j) return j.error();
    }
    tls_.reset();  // reconnect: a new Modbus link and data stream
    std::this_thread::sleep_for(backoff(attempt + 1));
  }
}

void Session::inventory_loop(int index) {
  int failures = 0;
  for (;;) {
    {
      std::unique_lock lock(inventory_mutex_);
      if (inventory_stop_ && inventory_rounds_ >= config_.inventory_rounds_min) return;
    }
    Status link = reader_ ? Status{} : connect_rfid();
    Result<std::vector<dev::rfid::TagRead>> reads = link ? reader_->inventory() : Result<std::vector<dev::rfid::TagRead>>(link.error());
    if (!reads) {
      ++failures;
      if (failures >= config_.retries.attempts) {
        std::lock_guard lock(inventory_mutex_);
        inventory_error_ = reads.error();
        inventory_changed_.notify_all();
        return;
      }
      note_retry(station_label(index, config_.plan.size()) + " inventory", failures, reads.error());
      reader_.reset();
      rfid_link_.reset();
      std::this_thread::sleep_for(backoff(failures));
      continue;
    }
    failures = 0;
    const double t = now_s();
    {
      std::lock_guard lock(inventory_mutex_);
      for (const auto& r : reads.value()) station_reads_.push_back({r.id, r.rssi_dbm.value_or(0.0), r.antenna, t});
      ++inventory_rounds_;
      inventory_changed_.notify_all();
    }
    std::unique_lock lock(inventory_mutex_);
    inventory_changed_.wait_for(lock, config_.inventory_period, [&] { return inventory_stop_ && inventory_rounds_ >= config_.inventory_rounds_min; });
  }
}

Status Session::run_station(int index) {
  const std::size_t n = config_.plan.size();
  const std::string label = station_label(index, n);
  int attempts = 0;
  StationRecord record;
  record.index = index;
  if (!journal_.has(Step::drive_done, index)) {
    if (progress_) progress_->set_label(label + " driving");
    if (Status s = drive(index, attempts); !s) return s;
  }
  record.T_world_scan_odometry = *journal_.find(Step::drive_done, index)->T_world_base * *config_.T_base_scanner;

  const bool need_scan = !journal_.has(Step::scan_done, index);
  const bool need_inventory = !journal_.has(Step::inventory_done, index);
  {
    std::lock_guard lock(inventory_mutex_);
    station_reads_.clear();
    inventory_rounds_ = 0;
    inventory_stop_ = false;
    inventory_error_.reset();
  }
  std::thread inventory;
  if (need_inventory) inventory = std::thread([this, index] { inventory_loop(index); });

  Status scan_status;
  if (need_scan) {
    auto cloud = scan_with_retries(index, attempts);
    if (!cloud) scan_status = cloud.error();
    else if (Status w = writer_.write_scan(index, cloud.value()); !w) scan_status = w;  // the store refused: stops the session
    else if (Status j = journal(Step::scan_done, index, cloud->size(), scan_file_name(index), std::nullopt, last_inclination_); !j) scan_status = j;
    else scan_status = localise(index, cloud.value(), record.T_world_scan_odometry);
  }
  if (inventory.joinable()) {  // at least rounds_min rounds, then it stops
    {
      std::lock_guard lock(inventory_mutex_);
      inventory_stop_ = true;
      inventory_changed_.notify_all();
    }
    inventory.join();
  }
  if (!scan_status) return scan_status;

  const JournalEntry* scanned = journal_.find(Step::scan_done, index);
  record.scan_file = scan_file_name(index);
  record.points = scanned->count;
  record.inclination = scanned->inclination;
  if (need_inventory) {
    std::vector<TagRead> reads;
    std::optional<Error> failed;
    {
      std::lock_guard lock(inventory_mutex_);
      reads = station_reads_;
      failed = inventory_error_;
    }
    // The reads a failed inventory did get are kept like any others (nothing acquired is
    // lost); the station's record then says the inventory is incomplete.
    if (Status s = writer_.write_tags(index, reads); !s) return s;
    if (failed) {
      record.failure = "RFID inventory failed: " + failed->message;
      std::lock_guard lock(summary_mutex_);
      summary_.failures.push_back(label + ": " + record.failure + " (the scan is kept)");
    } else if (Status s = journal(Step::inventory_done, index, reads.size(), tag_file_name(index)); !s) {
      return s;
    }
    record.tag_reads = std::move(reads);
  } else {
    auto reads = writer_.read_tags(index);
    if (!reads) return std::move(reads).error();
    record.tag_reads = std::move(reads).value();
  }
  record.attempts = std::max(1, attempts);
  const std::size_t distinct = distinct_tags(record.tag_reads);
  {
    std::lock_guard lock(summary_mutex_);
    summary_.points += record.points;
    summary_.tag_reads += record.tag_reads.size();
  }
  spdlog::info("{}: {} points ({:.2f} M points/s scanning), {} tag reads ({} tags){}", label, record.points,
               static_cast<double>(record.points) / std::max(1e-3, last_scan_seconds_) / 1e6, record.tag_reads.size(),
               distinct, record.failure.empty() ? "" : "; " + record.failure);
  if (Status s = writer_.put_station(std::move(record)); !s) return s;
  return journal(Step::station_done, index);
}

Result<ScanSessionSummary> Session::run() {
  const auto t0 = Clock::now();
  const std::size_t n = config_.plan.size();
  summary_.stations = n;
  // Where the base is: the last anchor of an interrupted run, or the configured start.
  if (auto a = anchor_file_.read(); a && options_.resume) {
    anchor_ = *a;
    anchor_has_travel_ = true;
  } else {
    const Eigen::Vector3d start = config_.start.value_or(Eigen::Vector3d::Zero());
    anchor_.T_world_base = pose_from_xyz_yaw(start.x(), start.y(), 0.0, deg_to_rad(start.z()));
  }
  const auto unix_ms = std::chrono::duration_cast<milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  if (Status s = journal(Step::session_started, -1, static_cast<std::size_t>(unix_ms), options_.resume ? "resume" : "new"); !s) {
    return s.error();
  }

  std::vector<std::pair<std::string, std::string>> devices;
  for (int attempt = 0;; ++attempt) {
    Status s = connect_robot();
    if (s) break;
    if (attempt + 1 >= config_.retries.attempts) return s.error();
    note_retry("robot connect", attempt + 1, s.error());
    std::this_thread::sleep_for(backoff(attempt + 1));
  }
  devices.emplace_back("robot", "AgileX V2 base on " + can_->name());
  if (Status s = connect_tls(); s) {
    if (auto id = tls_->identify()) {
      devices.emplace_back("tls", id->vendor + " " + id->model + " s/n " + id->serial + " fw " + std::to_string(id->firmware_major) + "." +
                                      std::to_string(id->firmware_minor) + "." + std::to_string(id->firmware_patch) + " at " +
                                      config_.tls.host + ":" + std::to_string(config_.tls.modbus_port));
    } else {
      spdlog::warn("TLS identity unknown: {}", id.error().message);
    }
  } else {
    spdlog::warn("{} (will retry at the first scan)", s.error().message);
  }
  if (Status s = connect_rfid(); s) {
    if (auto info = reader_->reader_info()) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "FEIG ISO-Host reader, firmware %u.%u, hw type 0x%02X", info->sw_rev >> 8, info->sw_rev & 0xFF, info->hw_type);
      devices.emplace_back("rfid", std::string(buf) + " at " + rfid_link_->endpoint());
    } else {
      spdlog::warn("RFID reader info unknown: {}", info.error().message);
    }
  } else {
    spdlog::warn("{} (will retry at the first inventory)", s.error().message);
  }
  if (Status s = writer_.set_devices(devices); !s) return s.error();
  start_keeper();
  // A reference scan where the base starts, the one pose it knows without odometry: the
  // stations are then placed in the plan frame itself, not in the first leg's drifted one.
  if (!options_.resume && config_.localise && options_.localise && config_.start) {
    int attempts = 0;
    if (auto cloud = scan_with_retries(-1, attempts)) {
      (void)options_.localise(-1, cloud.value(), anchor_.T_world_base * *config_.T_base_scanner);
    } else {
      spdlog::warn("no reference scan at the start pose ({}); stations are placed from the first one", cloud.error().message);
    }
  }

  ProgressOptions po;
  po.quiet = options_.quiet;
  po.unit = "points";
  for (std::size_t k = 0; k < n; ++k) {
    const int index = static_cast<int>(k);
    if (journal_.has(Step::station_done, index) || journal_.has(Step::station_failed, index)) {
      ++summary_.already_done;
      continue;
    }
    progress_ = std::make_unique<ProgressReporter>(station_label(index, n), 0, po);  // the scan sets its total
    Status s = run_station(index);
    progress_->finish();
    progress_.reset();
    if (s) {
      ++summary_.done;
      continue;
    }
    if (s.error().code.category() != dev::device_category()) {
      stop_keeper();
      return s.error();  // the session store failed: nothing more can be kept
    }
    ++summary_.failed;
    summary_.failures.push_back(station_label(index, n) + ": " + s.error().message);
    spdlog::error("{} failed: {}; the session goes on", station_label(index, n), s.error().message);
    StationRecord failed;
    failed.index = index;
    failed.status = "failed";
    failed.failure = s.error().message;
    failed.attempts = config_.retries.attempts;
    failed.T_world_scan_odometry = T_world_base_now() * *config_.T_base_scanner;
    if (Status w = writer_.put_station(failed); !w) return w.error();
    if (Status j = journal(Step::station_failed, index, 0, s.error().message); !j) return j.error();
  }
  stop_keeper();
  {
    std::lock_guard lock(robot_mutex_);
    if (robot_) (void)robot_->stop();
  }
  if (Status s = journal(Step::session_done, -1, summary_.done); !s) return s.error();
  std::set<std::string> tags;
  for (const auto& st : writer_.manifest().stations) {
    for (const auto& r : st.tag_reads) tags.insert(r.tag);
  }
  summary_.distinct_tags = tags.size();
  summary_.seconds = seconds_since(t0);
  return summary_;
}

}  // namespace

Result<ScanSessionSummary> run_scan_session(const StationConfig& config, const fs::path& session_dir, const ScanSessionOptions& options) {
  if (auto missing = check_complete(config)) return *missing;
  const bool exists = fs::exists(session_dir / "session.json");
  ScanSessionOptions run_options = options;
  if (options.resume && !exists) {
    // Killed before the manifest existed: nothing was finished, so resuming is starting.
    spdlog::warn("{}: no session stored yet, starting a new one", session_dir.string());
    run_options.resume = false;
  }
  if (!options.resume && exists) {
    return make_error(Errc::invalid_argument, (session_dir / "session.json").string() +
                                                  ": a session is already stored here; pass --resume to continue it or choose another --out");
  }
  if (Status s = ensure_directory(session_dir); !s) return s.error();
  auto lock = SessionLock::acquire(session_dir);
  if (!lock) return std::move(lock).error();

  std::optional<SessionWriter> writer;
  if (run_options.resume) {
    // Temporary files of a write that a crash interrupted: never part of the session.
    for (const char* sub : {"scans", "tags", ""}) {
      std::error_code ec;
      for (const auto& f : fs::directory_iterator(session_dir / sub, ec)) {
        if (f.path().filename().string().find(".tmp.") != std::string::npos) fs::remove(f.path(), ec);
      }
    }
    auto w = SessionWriter::open(session_dir);
    if (!w) return std::move(w).error();
    if (w->manifest().plan.size() != config.plan.size()) {
      return make_error(Errc::invalid_argument, (session_dir / "session.json").string() + ": its plan has " +
                                                    std::to_string(w->manifest().plan.size()) + " stations, the config " +
                                                    config.file.string() + " has " + std::to_string(config.plan.size()) +
                                                    "; resume with the config that started the session");
    }
    writer.emplace(std::move(w).value());
  } else {
    SessionManifest m;
    m.scene = config.scene.empty() ? std::string("site") : config.scene;
    m.scene_file = config.scene_file;
    m.seed = config.seed;
    m.created_utc = utc_now_iso8601();
    m.acquisition = "devices";
    m.scanner = *config.scanner;
    m.T_base_scanner = *config.T_base_scanner;
    m.plan = config.plan;
    auto w = SessionWriter::create(session_dir, m);
    if (!w) return std::move(w).error();
    writer.emplace(std::move(w).value());
  }
  auto journal = Journal::open(session_dir / "journal.jsonl");
  if (!journal) return std::move(journal).error();
  // The session clock starts at the first run's session_started (count = its Unix time in ms).
  double epoch_s = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  for (const auto& e : journal->entries()) {
    if (e.step == Step::session_started) {
      epoch_s = static_cast<double>(e.count) / 1000.0 - e.time_s;
      break;
    }
  }
  Session session(config, session_dir, run_options, *writer, journal.value(), epoch_s);
  auto result = session.run();
  if (!result && !run_options.resume) {
    // A new session that stopped before its first step (no device there) holds nothing
    // acquired: leave no session behind, so that the same command works once the devices do.
    const auto& entries = journal->entries();
    if (std::all_of(entries.begin(), entries.end(), [](const JournalEntry& e) { return e.step == Step::session_started; })) {
      std::error_code ec;
      for (const char* f : {"session.json", "journal.jsonl", "robot_pose.json"}) fs::remove(session_dir / f, ec);
      fs::remove(session_dir / "scans", ec);  // only when empty
      fs::remove(session_dir / "tags", ec);
    }
  }
  return result;
}

void print_summary(std::FILE* out, const ScanSessionSummary& s) {
  std::fprintf(out, "scan session: %zu stations: %zu done, %zu failed", s.stations, s.done, s.failed);
  if (s.already_done) std::fprintf(out, ", %zu finished before the resume", s.already_done);
  std::fprintf(out, "\n  %zu points, %zu tag reads, %zu distinct tags in the session\n", s.points, s.tag_reads, s.distinct_tags);
  std::fprintf(out, "  %.1f s: driving %.1f s, scanning %.1f s, transfer %.1f s, localising %.1f s, other %.1f s\n", s.seconds,
               s.drive_seconds, s.scan_seconds, s.transfer_seconds, s.localise_seconds,
               std::max(0.0, s.seconds - s.drive_seconds - s.scan_seconds - s.transfer_seconds - s.localise_seconds));
  std::fprintf(out, "  retried: %zu\n", s.retries.size());
  for (const auto& r : s.retries) std::fprintf(out, "    %s\n", r.c_str());
  if (!s.pauses.empty()) std::fprintf(out, "  paused: %zu\n", s.pauses.size());
  for (const auto& p : s.pauses) std::fprintf(out, "    %s\n", p.c_str());
  std::fprintf(out, "  failed: %zu\n", s.failures.size());
  for (const auto& f : s.failures) std::fprintf(out, "    %s\n", f.c_str());
}

}  // namespace tlsbim::acq

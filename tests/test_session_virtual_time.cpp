// The scanning session in this process on one VirtualClock (issue 15): the simulators of
// tests/data/station-room.yaml, the real drivers from apps/'s device factory (the base on an
// in-process CAN bus, the RFID reader on a pty, the TLS unit on Modbus TCP and its data port)
// and the orchestrator all wait on the same clock. Time moves only while every participant
// waits, so the scenarios take the machine's compute time, not the robot's driving time, and
// the same seed gives the same session, byte for byte. The operator's e-stop and a person
// stepping into the base's path act at simulated moments (ticks of the clock), not at
// wall-clock ones. test_scan_session.cpp runs the same kind of scenarios as a user does, over
// the CLI and the wall clock.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>

#include "../apps/src/device_factory.hpp"
#include "../apps/src/scan_localiser.hpp"
#include "../apps/src/station_from_scene.hpp"
#include "session_checks.hpp"
#include "tlsbim/acquisition/scan_session.hpp"
#include "tlsbim/common/clock.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/scene/floor_obstacles.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/simulators/site_simulators.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;
using namespace test;
using std::chrono::milliseconds;

fs::path fresh_dir(const std::string& name) { return fresh_session_dir("tlsbim-vt-" + name); }

// A site on its own virtual clock, and one session run against it.
struct VirtualSite {
  VirtualClock clock;
  std::unique_ptr<sim::SiteSimulators> simulators;
  acq::StationConfig config;

  explicit VirtualSite(const fs::path& dir, const sim::SiteFaults& faults = {}) {
    auto scene = sim::load_scene(kScene);
    EXPECT_TRUE(scene) << scene.error().message;
    fs::create_directories(dir);
    sim::SiteSimulatorsConfig c;
    c.dir = dir;
    c.threads = 2;
    c.faults = faults;
    c.clock = &clock;
    c.in_process_bus = true;
    auto s = sim::SiteSimulators::start(*scene, kScene, c);
    EXPECT_TRUE(s) << s.error().message;
    simulators = std::move(s).value();
    std::ofstream(dir / "station.yaml") << simulators->endpoints_yaml()
                                        << "retries: {attempts: 3, backoff_initial_s: 0.05, backoff_max_s: 0.2}\n"
                                        << "timeouts: {estop_wait_s: 20}\n";
    auto loaded = acq::load_station_config(dir / "station.yaml");
    EXPECT_TRUE(loaded) << loaded.error().message;
    config = std::move(loaded).value();
    const Status completed = app::complete_from_scene(config);
    EXPECT_TRUE(completed.ok()) << completed.error().message;
  }

  Result<acq::ScanSessionSummary> run(const fs::path& session, std::function<void(const acq::JournalEntry&)> on_step = {},
                                      bool resume = false) {
    app::DeviceWiring wiring;
    wiring.clock = &clock;
    wiring.open_can_bus = [this] { return simulators->robot_bus_node("driver"); };
    const auto devices = app::make_station_devices(config, wiring);
    app::ScanLocaliserConfig lc;
    lc.threads = 2;
    app::ScanLocaliser localiser(lc);
    acq::ScanSessionOptions options;
    options.quiet = true;
    options.resume = resume;
    options.clock = &clock;
    options.on_step = std::move(on_step);
    options.localise = [&](int station, const PointCloud& cloud, const Pose& prior) { return localiser.place(station, cloud, prior); };
    return acq::run_scan_session(config, session, *devices, options);
  }
};

double wall_seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TEST(VirtualTimeSession, TheSameSeedGivesTheSameSessionByteForByte) {
  const fs::path dir = fresh_dir("same");
  struct Run {
    std::map<int, acq::StationRecord> stations;
    Pose T_world_base_true;
    double simulated_s = 0.0;
  };
  std::vector<Run> runs;
  for (int k = 0; k < 2; ++k) {
    const fs::path site_dir = dir / ("site" + std::to_string(k));
    fs::create_directories(site_dir);
    VirtualSite site(site_dir);
    const auto t0 = std::chrono::steady_clock::now();
    auto summary = site.run(site_dir / "session");
    ASSERT_TRUE(summary) << summary.error().message;
    EXPECT_EQ(summary->done, 3u);
    EXPECT_EQ(summary->failed, 0u);
    expect_complete(site_dir / "session");
    runs.push_back({stations_of(site_dir / "session"), site.simulators->world().T_world_base(),
                    std::chrono::duration<double>(site.clock.elapsed()).count()});
    std::printf("run %d: %.1f s simulated in %.2f s of wall time\n", k, runs.back().simulated_s, wall_seconds_since(t0));
  }
  EXPECT_GT(runs[0].simulated_s, 10.0) << "three legs of about 2 m at 0.5 m/s at the most";
  // Station 2 has a planned heading of 90 deg; the others keep their heading of arrival.
  EXPECT_NEAR(rad_to_deg(yaw_of(runs[0].stations.at(1).T_world_scan_odometry)), 90.0, 3.0);
  // The true base ends near the last station, up to the drift model's bound (2 % and 1 deg
  // per m over 5.7 m of path in three legs, plus wheel slip).
  EXPECT_LT((runs[0].T_world_base_true.translation().head<2>() - Eigen::Vector2d(1.2, 1.9)).norm(), kDriftBound);
  // Each scan after the first placed the base against the earlier ones: the last placement is
  // where the base truly stands, up to the frame error of station 1's odometry (a 1 m first
  // leg: 2 cm and 1 deg, about 5 cm two metres on).
  {
    auto journal = acq::Journal::open(dir / "site0" / "session" / "journal.jsonl");
    ASSERT_TRUE(journal) << journal.error().message;
    ASSERT_TRUE(journal->has(acq::Step::localised, 1));
    const acq::JournalEntry* placed = journal->find(acq::Step::localised, 2);
    ASSERT_NE(placed, nullptr);
    const Pose& T_true = runs[0].T_world_base_true;
    const double placed_off = (placed->T_world_base->translation() - T_true.translation()).head<2>().norm();
    const double odometry_off = (journal->find(acq::Step::drive_done, 2)->T_world_base->translation() - T_true.translation()).head<2>().norm();
    std::printf("station 3: placed %.4f m from the truth, odometry %.4f m\n", placed_off, odometry_off);
    EXPECT_LT(placed_off, 0.10);
    EXPECT_LT(std::abs(rad_to_deg(wrap_angle(yaw_of(*placed->T_world_base) - yaw_of(T_true)))), 1.5);
  }
  EXPECT_EQ(runs[0].simulated_s, runs[1].simulated_s);
  EXPECT_TRUE(runs[0].T_world_base_true.isApprox(runs[1].T_world_base_true, 0.0)) << "the base stops at the same spot";
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE("station " + std::to_string(i));
    const auto& a = runs[0].stations.at(i);
    const auto& b = runs[1].stations.at(i);
    EXPECT_TRUE(a.T_world_scan_odometry.isApprox(b.T_world_scan_odometry, 0.0));
    EXPECT_EQ(file_bytes(dir / "site0" / "session" / a.scan_file), file_bytes(dir / "site1" / "session" / b.scan_file));
    EXPECT_EQ(file_bytes(dir / "site0" / "session" / acq::tag_file_name(i)),
              file_bytes(dir / "site1" / "session" / acq::tag_file_name(i)));
  }
  fs::remove_all(dir);
}

// The operator presses the e-stop as station 1 is finished and releases it 1.5 simulated
// seconds later: the session pauses, then finishes every station.
TEST(VirtualTimeSession, AnEstopPausesTheSessionUntilReleased) {
  const fs::path dir = fresh_dir("estop");
  VirtualSite site(dir);
  std::optional<Clock::time_point> pressed;
  std::mutex m;
  const auto hand = site.clock.every(milliseconds(100), [&] {
    std::lock_guard lock(m);
    if (pressed && site.clock.now() - *pressed >= milliseconds(1500)) {
      site.simulators->robot().set_estop(false);
      pressed.reset();
    }
  });
  bool once = false;
  auto summary = site.run(dir / "session", [&](const acq::JournalEntry& e) {
    std::lock_guard lock(m);
    if (e.step != acq::Step::station_done || once) return;
    once = true;
    site.simulators->robot().set_estop(true);
    pressed = site.clock.now();
  });
  ASSERT_TRUE(summary) << summary.error().message;
  EXPECT_EQ(summary->done, 3u);
  ASSERT_EQ(summary->pauses.size(), 1u);
  EXPECT_NE(summary->pauses[0].find("emergency stop engaged"), std::string::npos) << summary->pauses[0];
  expect_complete(dir / "session");
  fs::remove_all(dir);
}

// Someone steps into the base's path halfway from station 1 to 2 and away once it has backed
// off: the drive fails as obstructed, the session backs off, places the base by a scan and
// drives the leg again.
TEST(VirtualTimeSession, AnObstructedDriveBacksOffRelocalisesAndDrivesAgain) {
  const fs::path dir = fresh_dir("obstructed");
  VirtualSite site(dir);
  auto scene = sim::load_scene(kScene);
  ASSERT_TRUE(scene) << scene.error().message;
  const auto plain = std::make_shared<const sim::FloorObstacles>(sim::floor_obstacles(*scene));
  auto with_person = std::make_shared<sim::FloorObstacles>(*plain);
  with_person->solids.push_back({"a person", sim::Footprint::circle({2.9, 1.35}, 0.20)});
  sim::RobotSimulator& base = site.simulators->robot();
  std::mutex m;
  bool in_the_way = false, stepped_away = false;
  std::optional<Eigen::Vector2d> contact;
  const auto person = site.clock.every(milliseconds(50), [&] {
    std::lock_guard lock(m);
    if (!in_the_way || stepped_away) return;
    const Eigen::Vector2d at = site.simulators->world().T_world_base().translation().head<2>();
    if (!contact && base.stats().collisions > 0) contact = at;
    if (contact && (at - *contact).norm() > 0.2) {  // it backed off
      base.set_obstacles(plain);
      stepped_away = true;
    }
  });
  auto summary = site.run(dir / "session", [&](const acq::JournalEntry& e) {
    std::lock_guard lock(m);
    if (e.step != acq::Step::station_done || in_the_way) return;
    base.set_obstacles(with_person);
    in_the_way = true;
  });
  ASSERT_TRUE(summary) << summary.error().message;
  EXPECT_TRUE(stepped_away);
  EXPECT_EQ(base.stats().last_contact, "a person");
  EXPECT_EQ(summary->done, 3u);
  expect_complete(dir / "session");
  auto journal = acq::Journal::open(dir / "session" / "journal.jsonl");
  ASSERT_TRUE(journal) << journal.error().message;
  const acq::JournalEntry* retry = journal->find(acq::Step::retry, 1);
  ASSERT_NE(retry, nullptr);
  EXPECT_NE(retry->detail.find("obstructed"), std::string::npos) << retry->detail;
  fs::remove_all(dir);
}

// Cut data streams and broken RFID answers are retried; a station whose scanner keeps failing
// is recorded as failed and the session goes on.
TEST(VirtualTimeSession, DeviceFaultsAreRetriedAndAFailingStationIsRecorded) {
  {
    const fs::path dir = fresh_dir("faults");
    sim::SiteFaults faults;
    faults.tls.cut_stream_after_blocks = 0;
    faults.tls.cut_stream_times = 6;
    faults.rfid.clean_first = 2;
    faults.rfid.garbage_next = 4;
    VirtualSite site(dir, faults);
    auto summary = site.run(dir / "session");
    ASSERT_TRUE(summary) << summary.error().message;
    EXPECT_EQ(summary->done, 3u);
    const auto retried = [&](const std::string& what) {
      return std::any_of(summary->retries.begin(), summary->retries.end(), [&](const std::string& r) { return r.find(what) != std::string::npos; });
    };
    EXPECT_TRUE(retried("scan (attempt 2/3)")) << ::testing::PrintToString(summary->retries);
    EXPECT_TRUE(retried("inventory (attempt 2/3)")) << ::testing::PrintToString(summary->retries);
    expect_complete(dir / "session");
    fs::remove_all(dir);
  }
  {
    const fs::path dir = fresh_dir("failing");
    sim::SiteFaults faults;
    faults.tls.exception_input_register = 100;  // the state register answers with an exception, always
    VirtualSite site(dir, faults);
    auto summary = site.run(dir / "session");
    ASSERT_TRUE(summary) << summary.error().message;
    EXPECT_EQ(summary->done, 0u);
    EXPECT_EQ(summary->failed, 3u);
    const auto stations = stations_of(dir / "session");
    ASSERT_EQ(stations.size(), 3u);
    for (const auto& [i, s] : stations) {
      EXPECT_EQ(s.status, "failed");
      EXPECT_NE(s.failure.find("exception"), std::string::npos) << s.failure;
    }
    // The base still drove the whole plan: by its odometry it reached the last station (within
    // the controller's tolerance), and truly stands there up to the odometry's drift.
    auto journal = acq::Journal::open(dir / "session" / "journal.jsonl");
    ASSERT_TRUE(journal) << journal.error().message;
    const acq::JournalEntry* arrived = journal->find(acq::Step::drive_done, 2);
    ASSERT_NE(arrived, nullptr);
    EXPECT_LT((arrived->T_world_base->translation().head<2>() - Eigen::Vector2d(1.2, 1.9)).norm(), 0.05);
    const Eigen::Vector3d truth = site.simulators->world().T_world_base().translation();
    EXPECT_LT((truth.head<2>() - Eigen::Vector2d(1.2, 1.9)).norm(), kDriftBound);
    fs::remove_all(dir);
  }
}

// An RFID reader that breaks down in the middle of a station's inventory: the station is
// done with the failure on its record, and the reads the inventory did get are in its tags
// file as well as in session.json (nothing acquired is lost).
TEST(VirtualTimeSession, TagReadsOfAFailedInventoryAreKept) {
  const fs::path dir = fresh_dir("rfid-breaks");
  sim::SiteFaults faults;
  faults.rfid.clean_first = 2;        // reader info and the first inventory round, then ...
  faults.rfid.garbage_next = 100000;  // ... nothing but broken answers
  VirtualSite site(dir, faults);
  site.config.retries.attempts = 2;
  auto summary = site.run(dir / "session");
  ASSERT_TRUE(summary) << summary.error().message;
  const auto stations = stations_of(dir / "session");
  ASSERT_EQ(stations.size(), 3u);
  const acq::StationRecord& first = stations.at(0);
  EXPECT_EQ(first.status, "done");
  EXPECT_NE(first.failure.find("RFID inventory failed"), std::string::npos) << first.failure;
  EXPECT_EQ(tags_of(first), kTags);
  auto writer = acq::SessionWriter::open(dir / "session");
  ASSERT_TRUE(writer) << writer.error().message;
  auto stored = writer->read_tags(0);
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_EQ(stored->size(), first.tag_reads.size());
  fs::remove_all(dir);
}

// A stored session is not overwritten, and --resume with another plan is refused by name.
TEST(VirtualTimeSession, ResumeRefusesAnotherPlanAndNewRefusesAStoredSession) {
  const fs::path dir = fresh_dir("refuse");
  VirtualSite site(dir);
  auto first = site.run(dir / "session");
  ASSERT_TRUE(first) << first.error().message;
  auto again = site.run(dir / "session");
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("pass --resume to continue it"), std::string::npos) << again.error().message;
  site.config.plan = {{2.0, 2.0, std::nan("")}, {3.0, 3.0, std::nan("")}};
  auto other = site.run(dir / "session", {}, /*resume=*/true);
  ASSERT_FALSE(other);
  EXPECT_NE(other.error().message.find("its plan has 3 stations"), std::string::npos) << other.error().message;
  fs::remove_all(dir);
}

// The head hangs a few rows into every scan while the data stream waits for its next block:
// simulated time passes (the simulator's Clock::pass_time), the session's 0.5 s scan timeout
// runs out, the scan is aborted and retried, and each station fails with the timeout named,
// in a fraction of the stream's own 5 s; twice, with the same simulated times.
TEST(VirtualTimeSession, AScanThatStallsTimesOutAndIsAbortedWithinTheLimit) {
  std::vector<double> simulated;
  for (int k = 0; k < 2; ++k) {
    const fs::path dir = fresh_dir("stall" + std::to_string(k));
    sim::SiteFaults faults;
    faults.tls.hold_scan_after_rows = 10;
    VirtualSite site(dir, faults);
    site.config.timeouts.scan = milliseconds(500);
    site.config.retries.attempts = 2;
    const auto t0 = std::chrono::steady_clock::now();
    auto summary = site.run(dir / "session");
    const double wall_s = wall_seconds_since(t0);
    ASSERT_TRUE(summary) << summary.error().message;
    EXPECT_EQ(summary->done, 0u);
    EXPECT_EQ(summary->failed, 3u);
    for (const auto& [i, s] : stations_of(dir / "session")) {
      EXPECT_EQ(s.status, "failed");
      EXPECT_NE(s.failure.find("not finished within 0.5 s; aborted"), std::string::npos) << s.failure;
    }
    EXPECT_LT(wall_s, 4.0) << "6 timed-out scans ended by the session's timeout, not by the stream's 5 s each";
    simulated.push_back(std::chrono::duration<double>(site.clock.elapsed()).count());
    std::printf("stalled scans: %.2f s simulated in %.2f s of wall time\n", simulated.back(), wall_s);
    fs::remove_all(dir);
  }
  EXPECT_EQ(simulated[0], simulated[1]);
}

// The session stops dead after a random journaled step — the moment a kill lands between two
// writes — three times per seed, and each time resumes on the same site: every run ends
// with the stations and tags of an uninterrupted session, and nothing finished before a stop
// changes. (test_scan_session.cpp kills `tlsbim scan` with SIGKILL at wall-clock moments,
// inside writes too.)
struct Stopped {};

TEST(VirtualTimeSession, StoppedAfterRandomStepsResumesToTheUninterruptedStations) {
  const fs::path dir = fresh_dir("stops");
  std::map<int, acq::StationRecord> reference;
  std::size_t steps = 0;
  {
    VirtualSite site(dir / "reference");
    auto summary = site.run(dir / "reference" / "session", [&](const acq::JournalEntry&) { ++steps; });
    ASSERT_TRUE(summary) << summary.error().message;
    reference = stations_of(dir / "reference" / "session");
  }
  ASSERT_GT(steps, 10u);
  int stops = 0;
  for (std::uint64_t seed = 1; seed <= 7; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    Rng rng(derive_seed(seed, 0xC4A5, 1));
    const fs::path site_dir = dir / ("seed" + std::to_string(seed));
    VirtualSite site(site_dir);
    const fs::path session = site_dir / "session";
    std::map<fs::path, std::string> finished;
    bool resume = false;
    for (int k = 0; k < 3; ++k) {
      // Uniform within 60 % of a whole session's steps: a resumed run has fewer.
      const std::size_t stop_after = 1 + static_cast<std::size_t>(rng.uniform() * 0.6 * static_cast<double>(steps));
      std::size_t seen = 0;
      try {
        auto summary = site.run(session, [&](const acq::JournalEntry&) {
          if (++seen == stop_after) throw Stopped{};
        }, resume);
        ASSERT_TRUE(summary) << summary.error().message;
        break;  // it finished before the stop
      } catch (const Stopped&) {
        ++stops;
      }
      resume = true;
      for (const char* sub : {"scans", "tags"}) {
        std::error_code ec;
        for (const auto& f : fs::directory_iterator(session / sub, ec)) finished.emplace(f.path(), file_bytes(f.path()));
      }
    }
    auto summary = site.run(session, {}, resume);
    ASSERT_TRUE(summary) << summary.error().message;
    expect_resumed_like(session, reference, finished);
  }
  EXPECT_GE(stops, 20) << "stops that hit a running session";
  std::printf("%d stops in 7 seeds, each resumed to the uninterrupted session's stations and tags\n", stops);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tlsbim

// The scanning session end to end through the devices: `tlsbim scan` (the real drivers and
// the orchestrator, in a child process as a user runs it) against the device simulators of
// tests/data/station-room.yaml, served by this process on loopback and UNIX endpoints, on the
// wall clock: a simulator in another process, a second writer, and SIGKILL at wall-clock
// moments. Each scenario gets fresh simulators, so that its robot starts at the scene's start
// pose. Every other scenario (three stations and their localisation, e-stop, obstruction,
// faults, a failing station and a failing reader, a stalled head, a refused resume, stops at
// random steps) runs in-process on the virtual clock (test_session_virtual_time.cpp),
// deterministic and in a fraction of the time.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <functional>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "cli_run.hpp"
#include "session_checks.hpp"
#include "tlsbim/acquisition/journal.hpp"
#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/simulators/site_simulators.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;
using test::run;
using namespace test;

constexpr double kTimeScale = 10.0;  // the base's 500 ms watchdog is 50 ms of wall time

fs::path fresh_dir(const std::string& name) { return fresh_session_dir("tlsbim-scan-" + name); }

// The simulators of the scene and a station config naming them (the YAML tlsbim sim prints).
struct Site {
  std::unique_ptr<sim::SiteSimulators> simulators;
  fs::path config;

  static Site start(const fs::path& dir, const sim::SiteFaults& faults = {}) {
    auto scene = sim::load_scene(kScene);
    EXPECT_TRUE(scene) << scene.error().message;
    fs::create_directories(dir);
    sim::SiteSimulatorsConfig c;
    c.dir = dir;
    c.time_scale = kTimeScale;
    c.threads = 2;
    c.faults = faults;
    auto s = sim::SiteSimulators::start(*scene, kScene, c);
    EXPECT_TRUE(s) << s.error().message;
    Site site{std::move(s).value(), dir / "station.yaml"};
    std::ofstream(site.config) << site.simulators->endpoints_yaml()
                               << "retries: {attempts: 3, backoff_initial_s: 0.05, backoff_max_s: 0.2}\n"
                               << "timeouts: {estop_wait_s: 20}\n";
    return site;
  }
};

std::string scan_args(const Site& site, const fs::path& session, bool resume = false) {
  return "--quiet scan --config " + site.config.string() + " --out " + session.string() + (resume ? " --resume" : "");
}

// As a user runs it: `tlsbim sim` in one terminal, `tlsbim scan` in another, with a config
// that includes the endpoints the simulator printed.
TEST(ScanSession, AgainstTlsbimSimInAnotherProcess) {
  const fs::path dir = fresh_dir("sim");
  int out[2];
  ASSERT_EQ(::pipe(out), 0);
  const pid_t sim = ::fork();
  ASSERT_GE(sim, 0);
  if (sim == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    ::close(out[0]);
    ::execl(TLSBIM_EXE, TLSBIM_EXE, "--quiet", "sim", "--scene", kScene.c_str(), "--time-scale", "10", "--dir", dir.c_str(), "--duration",
            "120", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(out[1]);
  std::FILE* lines = ::fdopen(out[0], "r");
  std::string endpoints;
  char buf[512];
  while (std::fgets(buf, sizeof buf, lines) != nullptr) {
    endpoints += buf;
    if (std::string(buf).rfind("# end of endpoints", 0) == 0) break;
  }
  std::ofstream(dir / "endpoints.yaml") << endpoints;
  std::ofstream(dir / "station.yaml") << "include: endpoints.yaml\nretries: {attempts: 3, backoff_initial_s: 0.05}\n";
  const auto r = run("--quiet scan --config " + (dir / "station.yaml").string() + " --out " + (dir / "session").string());
  ::kill(sim, SIGTERM);
  int status = 0;
  ::waitpid(sim, &status, 0);
  std::fclose(lines);
  ASSERT_EQ(r.exit_code, 0) << r.output << "\nendpoints:\n" << endpoints;
  EXPECT_NE(r.output.find("3 stations: 3 done, 0 failed"), std::string::npos) << r.output;
  expect_complete(dir / "session");
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "tlsbim sim did not stop cleanly on SIGTERM";
  fs::remove_all(dir);
}

TEST(ScanSession, ASecondWriterIsRefused) {
  const fs::path dir = fresh_dir("lock");
  Site site = Site::start(dir);
  const fs::path session = dir / "session";
  fs::create_directories(session);
  auto lock = acq::SessionLock::acquire(session);  // this process writes the session now
  ASSERT_TRUE(lock) << lock.error().message;
  const auto r = run(scan_args(site, session));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("another process (pid " + std::to_string(::getpid()) + ") is writing this session"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(session / "session.json"));
  fs::remove_all(dir);
}

// When to kill a scanning process: after a delay, or as soon as its journal holds a line
// with `marker` (the journal is read as text: opening it as a Journal would cut a line the
// process is writing).
struct KillAt {
  std::chrono::milliseconds after{0};
  std::string marker;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Starts `tlsbim scan` and kills it with SIGKILL at `at`; false when it ended before.
bool kill_scan(const Site& site, const fs::path& session, bool resume, const KillAt& at) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<std::string> args = {TLSBIM_EXE, "--quiet", "scan", "--config", site.config.string(), "--out", session.string()};
    if (resume) args.push_back("--resume");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int devnull = ::open("/dev/null", O_WRONLY);
    ::dup2(devnull, 1);
    ::dup2(devnull, 2);
    ::execv(TLSBIM_EXE, argv.data());
    ::_exit(127);
  }
  const auto start = std::chrono::steady_clock::now();
  const auto give_up = start + std::chrono::seconds(60);
  int status = 0;
  for (;;) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return false;  // finished first
    const auto now = std::chrono::steady_clock::now();
    if (at.marker.empty() ? now - start >= at.after : read_text(session / "journal.jsonl").find(at.marker) != std::string::npos) break;
    if (now > give_up) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));  // the kill moment is the point, not a race
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return true;
}

// kill -9 at random moments (several seeds) and right after chosen steps, then --resume until
// the session finishes: the resumed session has exactly the stations, scans and tag reads of
// an uninterrupted one, and nothing finished before a kill changes.
TEST(ScanSession, KilledAtAnyMomentResumesWithNothingLostOrDuplicated) {
  const fs::path dir = fresh_dir("crash");
  // The uninterrupted reference, and how long a whole session takes.
  Site reference_site = Site::start(dir / "reference");
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(run(scan_args(reference_site, dir / "reference" / "session")).exit_code, 0);
  const double session_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  expect_complete(dir / "reference" / "session");
  const auto reference = stations_of(dir / "reference" / "session");
  reference_site.simulators.reset();

  struct Scenario {
    std::string name;
    std::vector<KillAt> kills;
  };
  std::vector<Scenario> scenarios;
  // Three kills per seed, each uniform within 60 % of a session's time from the start of its
  // run (a resumed run is shorter, so that most of them still hit).
  // (Twenty-odd stops at random steps run on the virtual clock in test_session_virtual_time.cpp;
  // here the kills are real, at wall-clock moments, inside writes too.)
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    Rng rng(derive_seed(seed, 0xC4A5, 0));
    Scenario sc{"seed " + std::to_string(seed), {}};
    for (int k = 0; k < 3; ++k) {
      sc.kills.push_back({std::chrono::milliseconds(static_cast<long>(rng.uniform() * 0.6 * session_s * 1000.0)), ""});
    }
    scenarios.push_back(sc);
  }
  // Steps a uniform moment seldom hits (the base's legs take most of the time).
  scenarios.push_back({"mid-scan", {{{}, "\"station\":1,\"step\":\"drive_done\""}}});
  scenarios.push_back({"mid-inventory", {{{}, "\"station\":1,\"step\":\"scan_done\""}}});
  scenarios.push_back({"twice mid-scan", {{{}, "\"station\":0,\"step\":\"drive_done\""}, {{}, "\"station\":2,\"step\":\"drive_done\""}}});
  scenarios.push_back({"leaving a station", {{{}, "\"station\":0,\"step\":\"station_done\""}}});
  int total_kills = 0;

  int index = 0;
  for (const Scenario& sc : scenarios) {
    SCOPED_TRACE(sc.name);
    const fs::path site_dir = dir / ("scenario" + std::to_string(index++));
    Site site = Site::start(site_dir);
    const fs::path session = site_dir / "session";
    int kills = 0;
    bool resume = false;
    std::string killed_after;  // the last journaled step before each kill
    std::map<fs::path, std::string> finished;  // scan and tag files present after a kill
    for (const KillAt& at : sc.kills) {
      if (!kill_scan(site, session, resume, at)) break;
      ++kills;
      resume = true;
      if (auto j = acq::Journal::open(session / "journal.jsonl"); j && !j->entries().empty()) {
        const auto& last = j->entries().back();
        killed_after += std::string(kills > 1 ? ", " : "") + acq::step_name(last.step) + (last.station >= 0 ? " " + std::to_string(last.station) : "");
      } else {
        killed_after += std::string(kills > 1 ? ", " : "") + "nothing journaled";
      }
      for (const char* sub : {"scans", "tags"}) {
        std::error_code ec;
        for (const auto& f : fs::directory_iterator(session / sub, ec)) {
          if (f.path().filename().string().find(".tmp.") == std::string::npos) finished.emplace(f.path(), file_bytes(f.path()));
        }
      }
    }
    const auto r = run(scan_args(site, session, resume));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    expect_resumed_like(session, reference, finished);
    std::error_code ec;
    for (const auto& f : fs::recursive_directory_iterator(session, ec)) {
      EXPECT_EQ(f.path().filename().string().find(".tmp."), std::string::npos) << f.path() << " left behind";
    }
    std::printf("%s: %d kill(s) (after: %s), resumed to 3/3 stations\n", sc.name.c_str(), kills, killed_after.c_str());
    total_kills += kills;
  }
  EXPECT_GE(total_kills, 8) << "kill points that hit a running session";
  std::printf("%d kill points in %zu scenarios, each resumed to the uninterrupted session's stations and tags\n", total_kills,
              scenarios.size());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tlsbim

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
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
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
    ::execl(TLSBIM_EXE, TLSBIM_EXE, "--quiet", "sim", "--scene", kScene.c_str(), "--time-scale", "20", "--dir", dir.c_str(), "--duration",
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

// When to kill a scanning process: once its run has journaled `new_lines` lines, or a line
// with `marker`, and `after` later (the journal is read as text: opening it as a Journal would
// cut a line the process is writing).
struct KillAt {
  std::size_t new_lines = 0;
  std::string marker;
  std::chrono::milliseconds after{0};
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::size_t lines_in(const std::string& text) { return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')); }

// Starts `tlsbim scan` and kills it with SIGKILL at `at`; false when it ended before.
bool kill_scan(const Site& site, const fs::path& session, bool resume, const KillAt& at) {
  std::vector<std::string> args = {TLSBIM_EXE, "--quiet", "scan", "--config", site.config.string(), "--out", session.string()};
  if (resume) args.push_back("--resume");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const fs::path journal = session / "journal.jsonl";
  const std::size_t lines_before = lines_in(read_text(journal));
  const pid_t pid = ::fork();  // the child only execs (this process has threads)
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    ::dup2(devnull, 1);
    ::dup2(devnull, 2);
    ::execv(TLSBIM_EXE, argv.data());
    ::_exit(127);
  }
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::optional<std::chrono::steady_clock::time_point> reached;
  if (at.marker.empty() && at.new_lines == 0) reached = std::chrono::steady_clock::now();
  std::uintmax_t journal_size = static_cast<std::uintmax_t>(-1);
  int status = 0;
  for (;;) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return false;  // finished first
    const auto now = std::chrono::steady_clock::now();
    std::error_code ec;
    if (const auto size = fs::file_size(journal, ec); !reached && !ec && size != journal_size) {  // a line more
      journal_size = size;
      const std::string text = read_text(journal);
      if (at.marker.empty() ? lines_in(text) >= lines_before + at.new_lines : text.find(at.marker) != std::string::npos) reached = now;
    }
    if ((reached && now - *reached >= at.after) || now > give_up) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));  // the kill moment is the point, not a race
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return true;
}

struct Scenario {
  std::string name;
  std::vector<KillAt> kills;
};

// One scenario on its own simulators: its kills, each followed by --resume, then a last
// --resume to the end. What a kill left finished is kept to compare with the end.
struct Interrupted {
  fs::path session;
  int kills = 0;
  std::string killed_after;  // the last journaled step before each kill
  std::map<fs::path, std::string> finished;  // scan and tag files present after a kill
  CliRun last_run;
};

Interrupted interrupt(const Scenario& sc, const fs::path& site_dir) {
  Site site = Site::start(site_dir);
  Interrupted out{site_dir / "session", 0, "", {}, {}};
  bool resume = false;
  for (const KillAt& at : sc.kills) {
    if (!kill_scan(site, out.session, resume, at)) break;
    ++out.kills;
    resume = true;
    const std::string sep = out.kills > 1 ? ", " : "";
    auto journal = acq::Journal::open(out.session / "journal.jsonl");
    if (journal && !journal->entries().empty()) {
      const auto& last = journal->entries().back();
      out.killed_after += sep + acq::step_name(last.step) + (last.station >= 0 ? " " + std::to_string(last.station) : "");
    } else {
      out.killed_after += sep + "nothing journaled";
    }
    // What the journal records as finished stays as it is. (A scan or tag file completed just
    // before the kill but not yet journaled is an unfinished step: resume does it again.)
    for (const auto& e : journal ? journal->entries() : std::vector<acq::JournalEntry>{}) {
      if (e.step != acq::Step::scan_done && e.step != acq::Step::inventory_done) continue;
      const fs::path file = out.session / e.detail;
      EXPECT_TRUE(fs::is_regular_file(file)) << file << " journaled but missing after a kill";
      out.finished.emplace(file, file_bytes(file));
    }
  }
  out.last_run = run(scan_args(site, out.session, resume));
  return out;
}

// kill -9 at random moments (several seeds) and right after chosen steps, then --resume until
// the session finishes: the resumed session has exactly the stations, scans and tag reads of
// an uninterrupted one, and nothing finished before a kill changes. The scenarios and the
// uninterrupted reference run at the same time, each against its own simulators: the time
// is the base's driving, not this machine's.
TEST(ScanSession, KilledAtAnyMomentResumesWithNothingLostOrDuplicated) {
  const fs::path dir = fresh_dir("crash");
  std::vector<Scenario> scenarios;
  // Three kills per seed, each at a uniform moment up to 0.4 s (a leg of the base) after a
  // uniform number of this run's journal lines (0 to 5 of a whole session's 17: a resumed
  // run journals fewer), so that they fall inside drives, scans, inventories and writes.
  // (Twenty-odd stops at random steps run on the virtual clock in test_session_virtual_time.cpp;
  // here the kills are real, at wall-clock moments, inside writes too.)
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    Rng rng(derive_seed(seed, 0xC4A5, 0));
    Scenario sc{"seed " + std::to_string(seed), {}};
    for (int k = 0; k < 3; ++k) {
      const auto lines = static_cast<std::size_t>(rng.uniform() * 6.0);
      sc.kills.push_back({lines, "", std::chrono::milliseconds(static_cast<long>(rng.uniform() * 400.0))});
    }
    scenarios.push_back(sc);
  }
  // Right after chosen steps.
  scenarios.push_back({"mid-scan", {{0, "\"station\":1,\"step\":\"drive_done\"", {}}}});
  scenarios.push_back({"mid-inventory", {{0, "\"station\":1,\"step\":\"scan_done\"", {}}}});
  scenarios.push_back({"twice mid-scan", {{0, "\"station\":0,\"step\":\"drive_done\"", {}}, {0, "\"station\":2,\"step\":\"drive_done\"", {}}}});
  scenarios.push_back({"leaving a station", {{0, "\"station\":0,\"step\":\"station_done\"", {}}}});

  std::vector<Interrupted> outcomes(scenarios.size());
  std::vector<std::thread> workers;
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    workers.emplace_back([&, i] { outcomes[i] = interrupt(scenarios[i], dir / ("scenario" + std::to_string(i))); });
  }
  // The uninterrupted reference, meanwhile.
  std::map<int, acq::StationRecord> reference;
  {
    Site reference_site = Site::start(dir / "reference");
    const auto r = run(scan_args(reference_site, dir / "reference" / "session"));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    expect_complete(dir / "reference" / "session");
    reference = stations_of(dir / "reference" / "session");
  }
  for (auto& w : workers) w.join();

  int total_kills = 0;
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    SCOPED_TRACE(scenarios[i].name);
    const Interrupted& o = outcomes[i];
    ASSERT_EQ(o.last_run.exit_code, 0) << o.last_run.output;
    expect_resumed_like(o.session, reference, o.finished);
    std::error_code ec;
    for (const auto& f : fs::recursive_directory_iterator(o.session, ec)) {
      EXPECT_EQ(f.path().filename().string().find(".tmp."), std::string::npos) << f.path() << " left behind";
    }
    std::printf("%s: %d kill(s) (after: %s), resumed to 3/3 stations\n", scenarios[i].name.c_str(), o.kills, o.killed_after.c_str());
    total_kills += o.kills;
  }
  EXPECT_GE(total_kills, 12) << "kill points that hit a running session";
  std::printf("%d kill points in %zu scenarios, each resumed to the uninterrupted session's stations and tags\n", total_kills,
              scenarios.size());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tlsbim

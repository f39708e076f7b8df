// The tlsbim program as a user runs it: help, scene listing, one-line errors, a scan to
// PCD, and the demo's session layout.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "session_checks.hpp"
#include "export_checks.hpp"
#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/pose_json.hpp"
#include "tlsbim/devices/can/virtual_can_channel.hpp"
#include "tlsbim/devices/rfid/rfid_reader.hpp"
#include "tlsbim/devices/rfid/tcp_transport.hpp"
#include "tlsbim/devices/robot/agilex_codec.hpp"
#include "tlsbim/devices/tls/tls_unit.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;

using test::CliRun;
using test::run;

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("tlsbim-cli-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

const std::string kBoxRoom = std::string(TLSBIM_TEST_DATA) + "/box-room.yaml";

TEST(Cli, HelpOnEveryCommand) {
  const CliRun top = run("--help");
  EXPECT_EQ(top.exit_code, 0);
  for (const char* cmd : {"scenes", "check-scene", "simulate-scan", "demo", "register", "model", "sim", "scan", "import", "export", "report", "fmdb"}) {
    EXPECT_NE(top.output.find(cmd), std::string::npos) << cmd;
    const CliRun sub = run(std::string(cmd) + " --help");
    EXPECT_EQ(sub.exit_code, 0) << cmd << ": " << sub.output;
    EXPECT_NE(sub.output.find("Usage"), std::string::npos) << cmd;
  }
}

TEST(Cli, ScanWithABadConfigSaysWhichFileAndKey) {
  const fs::path dir = fresh_dir("scan-config");
  const CliRun missing = run("scan --config " + (dir / "none.yaml").string() + " --out " + (dir / "s").string());
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find("none.yaml: cannot open the station config"), std::string::npos) << missing.output;
  std::ofstream(dir / "typo.yaml") << "robot: {can_bus: /tmp/x.sock}\ntls: {modbus: {port: 5020}}\nrfid: {tpc: {port: 1}}\n";
  const CliRun typo = run("scan --config " + (dir / "typo.yaml").string() + " --out " + (dir / "s").string());
  EXPECT_EQ(typo.exit_code, 1);
  EXPECT_NE(typo.output.find("typo.yaml:3: rfid.tpc: unknown key"), std::string::npos) << typo.output;
  std::ofstream(dir / "short.yaml") << "robot: {can_bus: /tmp/x.sock}\n";
  const CliRun incomplete = run("scan --config " + (dir / "short.yaml").string() + " --out " + (dir / "s").string());
  EXPECT_EQ(incomplete.exit_code, 1);
  EXPECT_NE(incomplete.output.find("the station config lacks"), std::string::npos) << incomplete.output;
  // Nothing listens on the bus: a clear device error, and no session left half-made.
  std::ofstream(dir / "nobody.yaml") << "robot: {can_bus: " << (dir / "none.sock").string()
                                      << "}\ntls: {modbus: {port: 9}}\nrfid: {tcp: {port: 9}}\nplan: [[1, 1]]\n"
                                         "scanner: {horizontal_step_deg: 1}\nT_base_scanner: [1,0,0,0, 0,1,0,0, 0,0,1,1.2, 0,0,0,1]\n"
                                         "retries: {attempts: 1}\n";
  const CliRun nobody = run("scan --config " + (dir / "nobody.yaml").string() + " --out " + (dir / "s").string());
  EXPECT_EQ(nobody.exit_code, 1);
  EXPECT_NE(nobody.output.find("none.sock"), std::string::npos) << nobody.output;
  EXPECT_FALSE(fs::exists(dir / "s" / "session.json")) << "a session that acquired nothing is left behind";
  fs::remove_all(dir);
}

TEST(Cli, ScenesListsTheBuiltInOnes) {
  const CliRun r = run("scenes");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("living-room"), std::string::npos);
  EXPECT_NE(r.output.find("school-floor"), std::string::npos);
  EXPECT_EQ(r.output.find("INVALID"), std::string::npos) << r.output;
}

// Global flags are taken before or after the subcommand (issue 15): `tlsbim demo --quiet`.
TEST(Cli, GlobalFlagsGoBeforeOrAfterTheSubcommand) {
  for (const char* args : {"-q scenes", "scenes --quiet", "scenes -j 2 -v", "check-scene living-room --threads 1 -q"}) {
    const CliRun r = run(args);
    EXPECT_EQ(r.exit_code, 0) << args << ": " << r.output;
    EXPECT_EQ(r.output.find("not expected"), std::string::npos) << args << ": " << r.output;
  }
  const CliRun late = run("demo --quiet --scene no-such-scene --out /nonexistent/x");
  EXPECT_NE(late.exit_code, 0);
  EXPECT_NE(late.output.find("no scene named 'no-such-scene'"), std::string::npos) << late.output;
  const CliRun bad_threads = run("scenes -j -3");
  EXPECT_NE(bad_threads.exit_code, 0);
}

TEST(Cli, BadSceneGivesOneLineAndNonZeroExit) {
  const fs::path dir = fresh_dir("bad");
  std::ofstream(dir / "bad.yaml") << "scene: bad\nrooms:\n  - {id: r, floor: 0, ceiling: 2, outline: [[0,0],[1,0]]}\nstations: [[0.5, 0.5]]\n";
  const CliRun r = run("check-scene " + (dir / "bad.yaml").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.output.rfind("tlsbim: error: " + (dir / "bad.yaml").string() + ":3:", 0), 0u) << r.output;
  EXPECT_NE(r.output.find("at least 3 vertices"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;

  const CliRun unknown = run("demo --scene no-such-scene --out " + (dir / "x").string());
  EXPECT_NE(unknown.exit_code, 0);
  EXPECT_NE(unknown.output.find("no scene named 'no-such-scene'"), std::string::npos) << unknown.output;
  const CliRun bad_at = run("simulate-scan --scene " + kBoxRoom + " --at 1,two --out " + (dir / "x.pcd").string());
  EXPECT_NE(bad_at.exit_code, 0);
  EXPECT_NE(bad_at.output.find("--at: 'two' is not a number"), std::string::npos) << bad_at.output;
  EXPECT_FALSE(fs::exists(dir / "x.pcd"));
  fs::remove_all(dir);
}

TEST(Cli, SimulateScanWritesAPcdInTheScannerFrame) {
  const fs::path dir = fresh_dir("scan");
  const CliRun r = run("--quiet simulate-scan --scene " + kBoxRoom + " --at 2.5,2,1.2,30 --out " + (dir / "s.pcd").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto cloud = read_pcd(dir / "s.pcd");
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_GT(cloud->size(), 200000u);
  // Scanner frame: the floor is 1.2 m below the origin. Only mixed pixels (on rays that
  // graze the door threshold) fall below it.
  const auto on_floor = std::count_if(cloud->points.begin(), cloud->points.end(), [](const auto& p) { return std::abs(p.z() + 1.2f) < 0.01f; });
  const auto below = std::count_if(cloud->points.begin(), cloud->points.end(), [](const auto& p) { return p.z() < -1.26f; });
  EXPECT_GT(static_cast<double>(on_floor), 0.10 * static_cast<double>(cloud->size()));
  EXPECT_LT(static_cast<double>(below), 0.005 * static_cast<double>(cloud->size()));
  fs::remove_all(dir);
}

TEST(Cli, DemoWritesTheSessionLayout) {
  const fs::path out = fresh_dir("demo");
  const CliRun r = run("--quiet demo --scene " + kBoxRoom + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 stations"), std::string::npos) << r.output;

  auto manifest = acq::read_session(out / "session");
  ASSERT_TRUE(manifest.ok()) << manifest.error().message;
  EXPECT_EQ(manifest->scene, "box-room");
  EXPECT_EQ(manifest->seed, 11u);
  ASSERT_EQ(manifest->stations.size(), 2u);
  // Acquired through the devices: their identities, the journal, and a tags file per station.
  EXPECT_EQ(manifest->acquisition, "devices");
  std::map<std::string, std::string> devices(manifest->devices.begin(), manifest->devices.end());
  ASSERT_EQ(devices.size(), 3u);
  EXPECT_NE(devices["tls"].find("SimTLS-360"), std::string::npos) << devices["tls"];
  EXPECT_NE(devices["rfid"].find("FEIG ISO-Host reader"), std::string::npos) << devices["rfid"];
  EXPECT_NE(devices["robot"].find("mem:robot"), std::string::npos) << devices["robot"];  // the in-process bus
  EXPECT_TRUE(fs::is_regular_file(out / "session" / "journal.jsonl"));
  EXPECT_TRUE(fs::is_regular_file(out / "session" / acq::tag_file_name(1)));
  EXPECT_NE(r.output.find("2/2 stations through the devices"), std::string::npos) << r.output;
  auto truth = read_json(out / "ground_truth" / "poses.json");
  ASSERT_TRUE(truth.ok());
  ASSERT_EQ(truth.value()["stations"].size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& s = manifest->stations[i];
    EXPECT_EQ(s.scan_file, acq::scan_file_name(static_cast<int>(i)));
    auto cloud = read_pcd(out / "session" / s.scan_file);
    ASSERT_TRUE(cloud.ok()) << cloud.error().message;
    EXPECT_EQ(cloud->size(), s.points);
    auto T_true = pose_from_json(truth.value()["stations"][i], "T_world_scan", "poses.json");
    ASSERT_TRUE(T_true.ok());
    // The prior is odometry: near the truth, not equal to it (the first leg has length 0).
    const double offset = (s.T_world_scan_odometry.translation() - T_true->translation()).norm();
    EXPECT_LT(offset, 0.5);
    if (i == 1) {
      EXPECT_GT(offset, 1e-6);
    }
  }
  EXPECT_TRUE(fs::is_regular_file(out / "ground_truth" / "ground_truth.json"));
  EXPECT_TRUE(fs::is_regular_file(out / "ground_truth" / "scene.ply"));
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << "temporary left behind: " << e.path();
  }

  // The pipeline behind acquisition: registration, then the structure stage with metrics.
  for (const char* file : {"registered.pcd", "poses.json", "model.json", "model.obj", "metrics.json"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  auto model = read_json(out / "model.json");
  ASSERT_TRUE(model.ok());
  EXPECT_EQ(model.value()["walls"].size(), 4u);
  ASSERT_EQ(model.value()["levels"][0]["rooms"].size(), 1u);
  // Floor, ceiling, 4 walls, and 5 faces per opening's pocket (jambs, head, sill or threshold,
  // pane): the box room's open door, closed door and window.
  EXPECT_EQ(model.value()["openings"].size(), 3u);
  EXPECT_EQ(model.value()["levels"][0]["rooms"][0]["brep"]["faces"].size(), 6u + 5u * model.value()["openings"].size());
  auto metrics = read_json(out / "metrics.json");
  ASSERT_TRUE(metrics.ok());
  EXPECT_EQ(metrics.value()["scene"], "box-room");
  EXPECT_EQ(metrics.value()["walls"]["matched"], 4);
  EXPECT_EQ(metrics.value()["walls"]["false"], 0);
  EXPECT_EQ(metrics.value()["openings"]["matched"], 3);
  EXPECT_EQ(metrics.value()["openings"]["false"], 0);
  EXPECT_TRUE(fs::is_regular_file(out / "opening_images" / "room-1_w0.png"));
  EXPECT_LT(metrics.value()["walls"]["delta_cm_mean"].get<double>(), 0.5);
  EXPECT_EQ(metrics.value()["registration"]["registered"], 2);
  EXPECT_TRUE(metrics.value()["timing_s"].contains("structure"));
  EXPECT_TRUE(fs::is_regular_file(out / "error_maps" / "room-1_w0.png"));
  {
    // One virtual clock for simulators, drivers and session: the same seed, the same run —
    // the same scans byte for byte and the same metrics, all but the stages' wall times.
    const fs::path twin = fresh_dir("demo-twin");
    const CliRun second = run("--quiet demo --scene " + kBoxRoom + " --out " + twin.string());
    ASSERT_EQ(second.exit_code, 0) << second.output;
    for (const char* scan : {"000.pcd", "001.pcd"}) {
      EXPECT_EQ(test::file_bytes(out / "session" / "scans" / scan), test::file_bytes(twin / "session" / "scans" / scan)) << scan;
    }
    auto twin_metrics = read_json(twin / "metrics.json");
    ASSERT_TRUE(twin_metrics.ok());
    nlohmann::json a = metrics.value(), b = twin_metrics.value();
    a.erase("timing_s");
    b.erase("timing_s");
    EXPECT_EQ(a, b) << "metrics.json differs between two demos of seed 11";
    fs::remove_all(twin);
  }
  // Re-running one stage alone, as a user would with other parameters.
  const CliRun remodel = run("--quiet model " + out.string());
  EXPECT_EQ(remodel.exit_code, 0) << remodel.output;
  EXPECT_NE(remodel.output.find("walls 4/4 matched"), std::string::npos) << remodel.output;

  // A second run must not overwrite what was acquired unless asked to.
  const auto before = fs::last_write_time(out / "session" / "scans" / "000.pcd");
  const CliRun again = run("--quiet demo --scene " + kBoxRoom + " --out " + out.string());
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.output.find("already holds a session"), std::string::npos) << again.output;
  EXPECT_EQ(fs::last_write_time(out / "session" / "scans" / "000.pcd"), before);
  const CliRun overwrite = run("--quiet demo --scene " + kBoxRoom + " --out " + out.string() + " --overwrite");
  EXPECT_EQ(overwrite.exit_code, 0) << overwrite.output;
  fs::remove_all(out);
}

// Issue 11's round trip: a demo session out as E57, back in through tlsbim import, registered
// and modelled again, gives the same metrics; web-e57 reads the export with every point.
TEST(Cli, ExportedE57ImportsBackToTheSameModel) {
  const fs::path dir = fresh_dir("e57-round-trip");
  const CliRun demo = run("--quiet demo --scene living-room --out " + (dir / "demo").string());
  ASSERT_EQ(demo.exit_code, 0) << demo.output;
  const CliRun exported = run("--quiet export " + (dir / "demo").string() + " --e57 " + (dir / "export").string() + " --ply " + (dir / "export").string());
  ASSERT_EQ(exported.exit_code, 0) << exported.output;
  EXPECT_TRUE(fs::is_regular_file(dir / "export" / "station_004.ply"));
  EXPECT_TRUE(fs::is_regular_file(dir / "export" / "registered.ply"));
  auto manifest = acq::read_session(dir / "demo" / "session");
  ASSERT_TRUE(manifest.ok());
  std::size_t points = 0;
  for (const auto& st : manifest->stations) points += st.points;

  const fs::path e57 = dir / "export" / "registered.e57";
  const std::string xyz = (dir / "web.xyz").string();
  const std::string web = std::string(TLSBIM_NODE) + " --no-warnings --experimental-wasm-modules " + TLSBIM_TEST_TOOLS + "/web_e57_xyz.mjs " +
                          TLSBIM_WEB_E57 + " " + e57.string() + " | wc -l > " + xyz;
  ASSERT_EQ(std::system(web.c_str()), 0);
  std::size_t web_points = 0;
  std::ifstream(xyz) >> web_points;
  EXPECT_EQ(web_points, points);

  const CliRun imported = run("--quiet import " + e57.string() + " --out " + (dir / "again" / "session").string());
  ASSERT_EQ(imported.exit_code, 0) << imported.output;
  EXPECT_NE(imported.output.find("5 stations"), std::string::npos) << imported.output;
  const CliRun registered = run("--quiet register " + (dir / "again" / "session").string() + " --truth " + (dir / "demo" / "ground_truth" / "poses.json").string());
  ASSERT_EQ(registered.exit_code, 0) << registered.output;
  fs::copy(dir / "demo" / "ground_truth", dir / "again" / "ground_truth", fs::copy_options::recursive);
  const CliRun modelled = run("--quiet model " + (dir / "again").string() + " --scene living-room");
  ASSERT_EQ(modelled.exit_code, 0) << modelled.output;

  auto before = read_json(dir / "demo" / "metrics.json");
  auto after = read_json(dir / "again" / "metrics.json");
  ASSERT_TRUE(before.ok() && after.ok());
  const auto& b = before.value();
  const auto& a = after.value();
  EXPECT_EQ(a["registration"]["registered"], b["registration"]["registered"]);
  EXPECT_NEAR(a["registration"]["rot_err_deg_max"].get<double>(), b["registration"]["rot_err_deg_max"].get<double>(), 0.01);
  EXPECT_NEAR(a["registration"]["trans_err_mm_max"].get<double>(), b["registration"]["trans_err_mm_max"].get<double>(), 0.5);
  EXPECT_EQ(a["walls"]["matched"], b["walls"]["matched"]);
  EXPECT_EQ(a["walls"]["false"], b["walls"]["false"]);
  EXPECT_EQ(a["columns"]["matched"], b["columns"]["matched"]);
  for (const char* m : {"alpha_deg_mean", "delta_cm_mean", "dw_cm_mean", "dh_cm_mean"}) {
    EXPECT_NEAR(a["walls"][m].get<double>(), b["walls"][m].get<double>(), 0.05) << m;
  }
  std::printf("round trip: registration %.4f / %.4f deg, %.3f / %.3f mm; walls %d / %d, alpha %.4f / %.4f deg, d_w %.4f / %.4f cm\n",
              b["registration"]["rot_err_deg_max"].get<double>(), a["registration"]["rot_err_deg_max"].get<double>(),
              b["registration"]["trans_err_mm_max"].get<double>(), a["registration"]["trans_err_mm_max"].get<double>(), b["walls"]["matched"].get<int>(),
              a["walls"]["matched"].get<int>(), b["walls"]["alpha_deg_mean"].get<double>(), a["walls"]["alpha_deg_mean"].get<double>(),
              b["walls"]["dw_cm_mean"].get<double>(), a["walls"]["dw_cm_mean"].get<double>());
  fs::remove_all(dir);
}

// Issue 13's inventory rounds: the site scanned again after one chair was moved and one
// wardrobe taken away, modelled against the first run's FM database: its report names exactly
// those two (the round basket's turn and the rest's centimetre-level differences between
// two registrations are not moves; nor are the two identical tables T2 and T3 side by side
// when they come out the other way round, each fitted on the other's place: measured so on
// 2026-12-25, reported as two moves of 0.82 m before places were matched by model).
TEST(Cli, ASecondInventoryRunNamesTheMovedChairAndTheRemovedWardrobe) {
  const fs::path dir = fresh_dir("inventory-rounds");
  const std::string first = std::string(TLSBIM_TEST_DATA) + "/furniture-room.yaml";
  std::ifstream in(first);
  std::string line, second;
  int moved = 0, removed = 0;
  while (std::getline(in, line)) {
    if (line.find("scene: furniture-room") == 0) line = "scene: furniture-room-later";
    if (line.find("{fm_id: C1,") != std::string::npos) {
      line = "  - {fm_id: C1, model: chair-4leg, room: office, pose: [0.60, 3.90, 45], tag: E2801170000002C100000002}";  // 1.79 m, 45 deg
      ++moved;
    }
    if (line.find("{fm_id: WR1,") != std::string::npos) {
      ++removed;
      continue;
    }
    second += line + "\n";
  }
  ASSERT_EQ(moved, 1);
  ASSERT_EQ(removed, 1);
  std::ofstream(dir / "later.yaml") << second;
  const CliRun a = run("--quiet demo --scene " + first + " --out " + (dir / "first").string());
  ASSERT_EQ(a.exit_code, 0) << a.output;
  const CliRun b = run("--quiet demo --scene " + (dir / "later.yaml").string() + " --out " + (dir / "later").string());
  ASSERT_EQ(b.exit_code, 0) << b.output;
  const CliRun again = run("--quiet model " + (dir / "later").string() + " --fmdb " + (dir / "first" / "site.fmdb").string());
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_NE(again.output.find("moved since the last run: 1, not seen: 1"), std::string::npos) << again.output;
  auto report = read_json(dir / "later" / "inventory.json");
  ASSERT_TRUE(report.ok()) << report.error().message;
  const auto& r = report.value();
  EXPECT_EQ(r["previous_run"], 1);
  EXPECT_EQ(r["not_seen_since_last_run"], nlohmann::json::array({"WR1"}));
  std::vector<std::string> moved_items;
  for (const auto& [room, entry] : r["rooms"].items()) {
    for (const auto& m : entry["moved"]) moved_items.push_back(m["fm_id"].get<std::string>());
  }
  EXPECT_EQ(moved_items, std::vector<std::string>{"C1"});
  fs::remove_all(dir);
}

// Bad scan files on the command line: one printable line naming the file, exit status 1,
// no session left; an unknown command is named.
TEST(Cli, ImportErrorsAreOneLineAndLeaveNothing) {
  const fs::path dir = fresh_dir("import-errors");
  std::ofstream(dir / "bad.e57", std::ios::binary) << std::string("ASTM-E57\x01\x00\x00\x00\xff\xfe garbage", 22) << std::string(2000, '\x07');
  const CliRun bad = run("import " + (dir / "bad.e57").string() + " --out " + (dir / "s").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("bad.e57"), std::string::npos) << bad.output;
  EXPECT_EQ(std::count(bad.output.begin(), bad.output.end(), '\n'), 1) << bad.output;
  for (char c : bad.output) EXPECT_TRUE(c == '\n' || std::isprint(static_cast<unsigned char>(c))) << bad.output;
  EXPECT_FALSE(fs::exists(dir / "s"));
  const CliRun units = run("import " + (dir / "bad.e57").string() + " --out " + (dir / "s").string() + " --units yards");
  EXPECT_EQ(units.exit_code, 1);
  EXPECT_NE(units.output.find("--units 'yards'"), std::string::npos) << units.output;
  const CliRun unknown = run("frobnicate");
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_NE(unknown.output.find("unknown command 'frobnicate'"), std::string::npos) << unknown.output;
  fs::remove_all(dir);
}

TEST(Cli, ModelNamesWhatIsMissing) {
  const fs::path dir = fresh_dir("model-missing");
  const CliRun r = run("model " + dir.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find((dir / "registered.pcd").string()), std::string::npos) << r.output;
  fs::remove_all(dir);
}

// tlsbim sim as a user runs it in another terminal: the real drivers talk to its endpoints.
TEST(Cli, SimServesEveryDeviceOnItsEndpoint) {
  int out[2];
  ASSERT_EQ(::pipe(out), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    ::close(out[0]);
    ::execl(TLSBIM_EXE, TLSBIM_EXE, "--quiet", "sim", "--scene", kBoxRoom.c_str(), "--duration", "60", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(out[1]);
  std::FILE* lines = ::fdopen(out[0], "r");
  std::map<std::string, std::string> endpoint;  // "section.key" -> value
  std::string section;
  char buf[512];
  while (std::fgets(buf, sizeof buf, lines) != nullptr) {
    std::string line(buf);
    if (line.rfind("# end of endpoints", 0) == 0) break;
    if (line.empty() || line[0] == '#') continue;
    const auto colon = line.find(':');
    const std::string key = line.substr(0, colon);
    std::string value = colon + 1 < line.size() ? line.substr(colon + 2) : "";
    if (!value.empty() && value.back() == '\n') value.pop_back();
    if (key[0] != ' ') {
      section = key;
      continue;
    }
    endpoint[section + "." + key.substr(2)] = value;
  }
  const auto port_of = [](const std::string& yaml_map) {
    return static_cast<std::uint16_t>(std::stoi(yaml_map.substr(yaml_map.find("port: ") + 6)));
  };
  ASSERT_TRUE(endpoint.count("robot.can_bus") && endpoint.count("rfid.tcp") && endpoint.count("tls.modbus"));

  auto transport = dev::rfid::TcpTransport::connect({"127.0.0.1", port_of(endpoint["rfid.tcp"])});
  ASSERT_TRUE(transport.ok()) << transport.error().message;
  dev::rfid::RfidReader reader(*transport.value());
  EXPECT_TRUE(reader.reader_info().ok());
  EXPECT_TRUE(reader.inventory().ok());

  auto unit = dev::tls::TlsUnit::connect("127.0.0.1", port_of(endpoint["tls.modbus"]));
  ASSERT_TRUE(unit.ok()) << unit.error().message;
  auto identity = unit.value()->identify();
  ASSERT_TRUE(identity.ok()) << identity.error().message;

  auto node = dev::VirtualCanChannel::connect(endpoint["robot.can_bus"]);
  ASSERT_TRUE(node.ok()) << node.error().message;
  bool system_state = false;
  for (int i = 0; i < 50 && !system_state; ++i) {
    auto frame = node.value()->receive(std::chrono::milliseconds(500));
    ASSERT_TRUE(frame.ok()) << frame.error().message;
    system_state = (frame->can_id & CAN_SFF_MASK) == dev::agx::kSystemStateId;
  }
  EXPECT_TRUE(system_state) << "no 0x211 system state on the bus";

  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  std::fclose(lines);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

// The living room's three openings in a metrics.json `openings` block: each found with its
// type and state, its centre within max_dc_cm, none false.
void expect_living_room_openings(const nlohmann::json& openings, double max_dc_cm) {
  EXPECT_EQ(openings.value("matched", 0), 3);
  EXPECT_EQ(openings.value("false", -1), 0);
  for (const auto& o : openings["per_opening"]) {
    const std::string id = o.value("gt", std::string());
    EXPECT_EQ(o.value("type", std::string()), o.value("gt_type", std::string("?"))) << id;
    EXPECT_EQ(o.value("state", std::string()), o.value("gt_state", std::string("?"))) << id;
    EXPECT_LE(o.value("dc_cm", 1e9), max_dc_cm) << id;
  }
}

// The living room on the noisy profile (10 mm, 1 deg steps, 1 deg tilt, self-returns) through
// the devices, the way a user runs it: every wall and every opening found, none false, and
// the furniture without a false placement. The closed door D2's leaf stands 12.5 mm behind
// the face, about the noise: its set-back cells stopped 15 cm short of the leaf's side and the
// door came out 36 cm too narrow (d_c 9.4 cm) until the sides were located on the whole
// profile. W1's left side is hidden behind the curtain: it was taken one molding width in from
// the image cell where the wall shows again (d_c 3.36 cm); now from the wall's last points,
// less the part of the molding seen past the curtain (2.36 cm).
TEST(Cli, NoisyLivingRoomThroughTheDevicesFindsWallsOpeningsAndFurniture) {
  const fs::path out = fresh_dir("noisy-living");
  const CliRun demo = run("--quiet demo --scene living-room --scanner-profile noisy --out " + out.string());
  ASSERT_EQ(demo.exit_code, 0) << demo.output;
  auto metrics = read_json(out / "metrics.json");
  ASSERT_TRUE(metrics.ok()) << metrics.error().message;
  const auto& walls = (*metrics)["walls"];
  EXPECT_EQ(walls.value("matched", 0), 16);
  EXPECT_EQ(walls.value("false", -1), 0);
  const auto& openings = (*metrics)["openings"];
  expect_living_room_openings(openings, 3.0);
  for (const auto& o : openings["per_opening"]) {
    if (o.value("gt", std::string()) == "D2") {
      EXPECT_LE(o.value("dw_cm", 1e9), 3.0);
    }
  }
  // Issue 13 on the same run, its noisy target: every item, d <= 1.5 cm, no flips (12: the
  // third identical dining chair scored P 68.9 % against 70 % while the samples between two
  // 1 deg scan lines counted as misses; 9 before that rule, 3 when a fit was chosen by its
  // facing surface alone), none false: the round basket B1 fitted the square basket B2's
  // place nearly as well as its own until the best places were scored on what the stations saw.
  const auto& furniture = (*metrics)["furniture"];
  EXPECT_EQ(furniture.value("matched", 0), 12);
  EXPECT_EQ(furniture.value("false", -1), 0);
  ASSERT_TRUE(furniture.contains("per_item"));
  for (const auto& item : furniture["per_item"]) {
    const std::string id = item.value("fm_id", std::string("?"));
    EXPECT_LE(item.value("d_cm", 1e9), 1.5) << id;
    EXPECT_LT(item.value("mu_deg", 1e9), 10.0) << id << ": flipped";
  }
  fs::remove_all(out);
}

// Rougher still (15 mm + 0.3 mm/m at 1 degree, 2 degree tilt), through the devices: the open
// door D1 came out a passage (its leaf's points near the hinge lie farther off its line than
// 0.06 rad at that noise), the closed door D2 was missed (its 2 cm set-back within a 7 cm
// cell's noise) and the square basket B2 too (its region 0.40 x 0.33 m with the points
// scattered past its faces). Measured now: 3/3 with type and state, d_c 0.41 / 0.77 / 2.76 cm;
// 12/12 items, worst d 0.94 cm; 16/16 walls.
TEST(Cli, RoughLivingRoomThroughTheDevices) {
  const fs::path out = fresh_dir("rough-living");
  const CliRun demo = run("--quiet demo --scene living-room --scanner-profile rough --out " + out.string());
  ASSERT_EQ(demo.exit_code, 0) << demo.output;
  auto metrics = read_json(out / "metrics.json");
  ASSERT_TRUE(metrics.ok()) << metrics.error().message;
  EXPECT_EQ((*metrics)["walls"].value("matched", 0), 16);
  EXPECT_EQ((*metrics)["walls"].value("false", -1), 0);
  expect_living_room_openings((*metrics)["openings"], 3.0);
  const auto& furniture = (*metrics)["furniture"];
  EXPECT_EQ(furniture.value("matched", 0), 12);
  EXPECT_EQ(furniture.value("false", -1), 0);
  for (const auto& item : furniture["per_item"]) EXPECT_LE(item.value("d_cm", 1e9), 1.5) << item.value("fm_id", std::string("?"));
  fs::remove_all(out);
}

// Sparser than the default (0.5 deg, 10 mm, 1 deg tilt, dropouts), through the devices. The
// school's corridor north face at its east end lies 30 m from the nearest corridor station
// and holds fewer points than classroom 5's face 0.15 m behind it: a ragged 0.61 m top-view
// line fitted that face, a false wall that cut the corridor's north wall in three (24/24 and
// 2 false, d_w 24.8 cm), until a line on another room's face behind a wall line of its own
// room was left unfitted (measured now 0 false, d_w 0.15 cm). The living room's closed door D2
// was missed: its left side's profile fell at the corner 0.5 m beyond it, where the wall turns
// away, and that split won over the rise from the leaf (now d_c 0.20 cm). Neither shows at
// the true poses without the scans' conditioning.
TEST(Cli, SparseProfileThroughTheDevices) {
  const fs::path out = fresh_dir("sparse");
  for (const std::string scene : {"living-room", "school-floor"}) {
    const CliRun demo = run("--quiet demo --scene " + scene + " --scanner-profile sparse --out " + (out / scene).string());
    ASSERT_EQ(demo.exit_code, 0) << demo.output;
    auto metrics = read_json(out / scene / "metrics.json");
    ASSERT_TRUE(metrics.ok()) << metrics.error().message;
    const auto& r = (*metrics)["registration"];
    EXPECT_EQ(r.value("registered", 0), r.value("stations", -1)) << scene;
    EXPECT_LT(r.value("trans_err_mm_max", 1e9), 10.0) << scene;
    EXPECT_LT(r.value("rot_err_deg_max", 1e9), 0.1) << scene;
    const auto& walls = (*metrics)["walls"];
    EXPECT_EQ(walls.value("missed", -1), 0) << scene << ": " << walls["missed_ids"].dump();
    EXPECT_EQ(walls.value("false", -1), 0) << scene << ": " << walls["false_ids"].dump();
    EXPECT_LE(walls.value("dw_cm_mean", 1e9), 1.0) << scene;
    const auto& openings = (*metrics)["openings"];
    EXPECT_EQ(openings.value("missed", -1), 0) << scene << ": " << openings["missed_ids"].dump();
    EXPECT_EQ(openings.value("false", -1), 0) << scene;
    for (const auto& o : openings["per_opening"]) EXPECT_LE(o.value("dc_cm", 1e9), 3.0) << scene << " " << o.value("gt", std::string());
    const auto& furniture = (*metrics)["furniture"];
    EXPECT_EQ(furniture.value("missed", -1), 0) << scene << ": " << furniture["missed_ids"].dump();
    EXPECT_EQ(furniture.value("false", -1), 0) << scene;
  }
  fs::remove_all(out);
}

// Issue 13's own furniture scene (tests/data/furniture-room.yaml) through the devices on
// profiles noisier and sparser than the default: every item, none false, d <= 1.5 cm (the
// issue's noisy target; 2.5 cm on the rough profile, 15 mm against 10 mm: measured T2 1.89). The
// chair C1 drawn up to the table T1 showed one leg spot of at least 3 points on the noisy
// and rough profiles (1 deg steps), so it had no proposal (6 of 7) until a chair whose legs
// show too few spots was looked for by its seat.
TEST(Cli, OwnFurnitureSceneOnNoisierAndSparserProfiles) {
  const fs::path out = fresh_dir("furniture-profiles");
  for (const std::string profile : {"noisy", "rough", "sparse"}) {
    const CliRun demo = run("--quiet demo --scene " + std::string(TLSBIM_TEST_DATA) + "/furniture-room.yaml --scanner-profile " + profile +
                            " --out " + (out / profile).string());
    ASSERT_EQ(demo.exit_code, 0) << demo.output;
    auto metrics = read_json(out / profile / "metrics.json");
    ASSERT_TRUE(metrics.ok()) << metrics.error().message;
    const auto& f = (*metrics)["furniture"];
    EXPECT_EQ(f.value("matched", 0), 7) << profile << ": missed " << f["missed_ids"].dump();
    EXPECT_EQ(f.value("false", -1), 0) << profile << ": " << f["false_ids"].dump();
    for (const auto& item : f["per_item"]) {
      EXPECT_LE(item.value("d_cm", 1e9), profile == "rough" ? 2.5 : 1.5) << profile << " " << item.value("fm_id", std::string("?"));
      EXPECT_LT(item.value("mu_deg", 1e9), 10.0) << profile << " " << item.value("fm_id", std::string("?")) << ": flipped";
    }
  }
  fs::remove_all(out);
}

// The built-in scenes end to end: 5 scans for the living room at the default density, 30
// for the school floor (at a coarser step to keep the suite quick).
TEST(Cli, DemoScansEveryPlannedStationOfTheBuiltInScenes) {
  const fs::path out = fresh_dir("builtin");
  const CliRun living = run("--quiet demo --scene living-room --out " + (out / "living").string());
  ASSERT_EQ(living.exit_code, 0) << living.output;
  auto lm = acq::read_session(out / "living" / "session");
  ASSERT_TRUE(lm.ok()) << lm.error().message;
  EXPECT_EQ(lm->stations.size(), 5u);
  for (const auto& s : lm->stations) EXPECT_GT(s.points, 1'000'000u) << s.scan_file;

  const CliRun school = run("--quiet demo --scene school-floor --step 1.0 --out " + (out / "school").string());
  ASSERT_EQ(school.exit_code, 0) << school.output;
  auto sm = acq::read_session(out / "school" / "session");
  ASSERT_TRUE(sm.ok()) << sm.error().message;
  EXPECT_EQ(sm->stations.size(), 30u);
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(out / "school" / "session" / "scans")) files += e.path().extension() == ".pcd";
  EXPECT_EQ(files, 30u);
  // The noisy profile (10 mm, 1 deg steps, tilt, self-returns) through the devices: the base
  // localises at every station (at 25 % overlap it lost C2, ran into a door jamb and 18
  // stations failed), so every station is scanned.
  const CliRun noisy = run("--quiet demo --scene school-floor --scanner-profile noisy --out " + (out / "noisy").string());
  ASSERT_EQ(noisy.exit_code, 0) << noisy.output;
  auto nm = acq::read_session(out / "noisy" / "session");
  ASSERT_TRUE(nm.ok()) << nm.error().message;
  EXPECT_EQ(nm->stations.size(), 30u);
  for (const auto& s : nm->stations) EXPECT_EQ(s.status, "done") << s.index << ": " << s.failure;
  // Registered means right (within 5 cm and 0.5 deg), on the virtual clock run to run. At
  // 1 deg steps the school's corridor pairs came out short along its axis (normals of
  // line-like neighbourhoods tilted to the ray): a contradicted bridge left 4/30 unverified
  // at the default noise and 17/30 on the noisy profile (77 mm off before they were
  // unverified). Measured now: 30/30 within 0.018 deg / 3.7 mm, and 30/30 within 0.038 deg /
  // 14.1 mm on the noisy profile.
  for (const auto& [name, expected] : {std::pair{std::string("living"), 5}, std::pair{std::string("school"), 30}, std::pair{std::string("noisy"), 30}}) {
    auto poses = read_json(out / name / "poses.json");
    ASSERT_TRUE(poses.ok()) << poses.error().message;
    int registered = 0;
    for (const auto& st : (*poses)["stations"]) {
      registered += st.value("registered", false) ? 1 : 0;
      if (!st.value("registered", false)) {
        EXPECT_FALSE(st.value("reason", std::string()).empty()) << name << " station " << st.value("index", -1);
      }
    }
    EXPECT_GE(registered, expected) << name;
    auto metrics = read_json(out / name / "metrics.json");
    ASSERT_TRUE(metrics.ok()) << metrics.error().message;
    const auto& r = (*metrics)["registration"];
    EXPECT_LT(r.value("trans_err_mm_max", 1e9), 50.0) << name;
    EXPECT_LT(r.value("rot_err_deg_max", 1e9), 0.5) << name;
    // Lines no surface backs are unobserved boundaries, not walls (3 false walls in the noisy
    // school's partial model before). The noisy school's corridor west end is seen 5-6 m away
    // at 1 deg steps and its top view runs jagged there: the north wall's last metre, fitted on
    // the classroom's face behind it and cut from the rest by a 0.4 m unobserved stretch, was a
    // false wall (d_w 14.3 cm) until unbacked runs were dropped as one (measured: 0, 0.41 cm).
    EXPECT_EQ((*metrics)["walls"].value("false", -1), 0) << name << ": " << (*metrics)["walls"]["false_ids"].dump();
    EXPECT_EQ((*metrics)["walls"].value("missed", -1), 0) << name << ": " << (*metrics)["walls"]["missed_ids"].dump();
    EXPECT_LE((*metrics)["walls"].value("dw_cm_mean", 1e9), 2.0) << name;
    // Issue 13's noisy target on the school, not reached: measured 42 of 54, 0 false, worst d
    // 1.16 cm (37 of 54 and the round basket B03 false on the square B02's place, worst 2.45 cm,
    // before the two-way ICP, the self-shadow and the cloud's left-out bands in the score; 40
    // before a basket's region was looked at again without its pixels of one point: B02; 41
    // before a chair whose legs show too few spots was looked for by its seat: C23).
    if (name == "noisy") {
      const auto& f = (*metrics)["furniture"];
      EXPECT_EQ(f.value("false", -1), 0) << f["false_ids"].dump();
      EXPECT_GE(f.value("matched", 0), 42);
      for (const auto& item : f["per_item"]) EXPECT_LE(item.value("d_cm", 1e9), 1.5) << item.dump();
    }
  }

  // Issue 12's default-profile figures through the devices: doors within 1 cm (centre, width,
  // height), the curtained window's centre within 3 cm. D1's leaf stands open on its hinge
  // and its thickness shades the reveal's first centimetres there: the side fell back on the
  // image's cell (d_c 1.78 cm, d_w 3.48 cm) until the reveal further back was used.
  {
    auto metrics = read_json(out / "living" / "metrics.json");
    ASSERT_TRUE(metrics.ok()) << metrics.error().message;
    const auto& openings = (*metrics)["openings"];
    EXPECT_EQ(openings.value("matched", 0), 3);
    EXPECT_EQ(openings.value("false", -1), 0);
    for (const auto& o : openings["per_opening"]) {
      const std::string id = o.value("gt", std::string());
      if (o.value("gt_type", std::string()) == "door") {
        EXPECT_LE(o.value("dc_cm", 1e9), 1.0) << id;
        EXPECT_LE(o.value("dw_cm", 1e9), 1.0) << id;
        EXPECT_LE(o.value("dh_cm", 1e9), 1.0) << id;
      } else {
        EXPECT_LE(o.value("dc_cm", 1e9), 3.0) << id;
      }
    }
  }

  // Issue 14: the demo's model.ifc through both readers and its report in Chromium.
  for (const char* name : {"living", "school"}) {
    EXPECT_NE((name == std::string("living") ? living : school).output.find("model.ifc"), std::string::npos);
    test::expect_ifc_of_model_dir(out / name);
    double seconds = 0.0;
    test::expect_report_of_model_dir(out / name, &seconds);
    ::testing::Test::RecordProperty(std::string(name) + "_report_render_s", std::to_string(seconds));
  }
  // tlsbim export --ifc writes the same model with the same GlobalIds; tlsbim report regenerates the page.
  const CliRun exported = run("--quiet export " + (out / "living").string() + " --ifc " + (out / "ifc").string());
  ASSERT_EQ(exported.exit_code, 0) << exported.output;
  const auto global_ids = [](const fs::path& file) {
    std::vector<std::string> ids;
    std::ifstream in(file);
    for (std::string line; std::getline(in, line);) {
      if (line.find("=IFCWALL(") != std::string::npos || line.find("=IFCSPACE(") != std::string::npos || line.find("=IFCFURNITURE(") != std::string::npos) {
        ids.push_back(line.substr(line.find("('") + 2, 22));
      }
    }
    return ids;
  };
  const auto ids = global_ids(out / "living" / "model.ifc");
  EXPECT_GE(ids.size(), 17u);
  EXPECT_EQ(global_ids(out / "ifc" / "model.ifc"), ids);
  fs::remove(out / "living" / "report.html");
  const CliRun report = run("--quiet report " + (out / "living").string());
  ASSERT_EQ(report.exit_code, 0) << report.output;
  EXPECT_TRUE(fs::is_regular_file(out / "living" / "report.html"));
  const CliRun no_model = run("--quiet report " + (out / "living" / "session").string());
  EXPECT_NE(no_model.exit_code, 0);
  EXPECT_NE(no_model.output.find("model.json"), std::string::npos) << no_model.output;
  fs::remove_all(out);
}

}  // namespace
}  // namespace tlsbim

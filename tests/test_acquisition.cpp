// The session store's pieces on their own: the journal (torn lines, reopen), the session
// lock, and the station config loader (every error names file, line and key).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "tlsbim/acquisition/journal.hpp"
#include "tlsbim/acquisition/odometry_anchor.hpp"
#include "tlsbim/acquisition/station_config.hpp"

namespace tlsbim::acq {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("tlsbim-acq-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(Journal, AppendedEntriesComeBackAfterReopening) {
  const fs::path dir = fresh_dir("journal");
  {
    auto j = Journal::open(dir / "journal.jsonl");
    ASSERT_TRUE(j) << j.error().message;
    JournalEntry drive;
    drive.step = Step::drive_done;
    drive.station = 2;
    drive.time_s = 12.5;
    drive.T_world_base = pose_from_xyz_yaw(1.0, 2.0, 0.0, 0.5);
    ASSERT_TRUE(j->append(drive));
    JournalEntry scan;
    scan.step = Step::scan_done;
    scan.station = 2;
    scan.count = 1351800;
    scan.detail = "scans/002.pcd";
    ASSERT_TRUE(j->append(scan));
  }
  auto j = Journal::open(dir / "journal.jsonl");
  ASSERT_TRUE(j) << j.error().message;
  ASSERT_EQ(j->entries().size(), 2u);
  const JournalEntry* drive = j->find(Step::drive_done, 2);
  ASSERT_NE(drive, nullptr);
  EXPECT_DOUBLE_EQ(drive->time_s, 12.5);
  ASSERT_TRUE(drive->T_world_base);
  EXPECT_LT((drive->T_world_base->translation() - Eigen::Vector3d(1.0, 2.0, 0.0)).norm(), 1e-12);
  EXPECT_NEAR(yaw_of(*drive->T_world_base), 0.5, 1e-12);
  EXPECT_EQ(j->find(Step::scan_done, 2)->count, 1351800u);
  EXPECT_EQ(j->find(Step::scan_done, 2)->detail, "scans/002.pcd");
  EXPECT_FALSE(j->has(Step::station_done, 2));
  fs::remove_all(dir);
}

TEST(Journal, ATornLastLineIsDroppedAndCutOff) {
  const fs::path dir = fresh_dir("torn");
  const fs::path file = dir / "journal.jsonl";
  std::ofstream(file) << "{\"step\":\"session_started\",\"time_s\":0}\n{\"step\":\"drive_do";
  {
    auto j = Journal::open(file);
    ASSERT_TRUE(j) << j.error().message;
    EXPECT_EQ(j->entries().size(), 1u);
    JournalEntry e;
    e.step = Step::station_done;
    e.station = 0;
    ASSERT_TRUE(j->append(e));
  }
  auto j = Journal::open(file);
  ASSERT_TRUE(j) << j.error().message;
  ASSERT_EQ(j->entries().size(), 2u);
  EXPECT_EQ(j->entries()[1].step, Step::station_done);
  fs::remove_all(dir);
}

TEST(Journal, ABrokenLineInTheMiddleIsAnErrorNamingTheLine) {
  const fs::path dir = fresh_dir("broken");
  const fs::path file = dir / "journal.jsonl";
  std::ofstream(file) << "{\"step\":\"session_started\"}\n{broken\n{\"step\":\"session_done\"}\n";
  auto j = Journal::open(file);
  ASSERT_FALSE(j);
  EXPECT_NE(j.error().message.find("journal.jsonl:2: broken journal line"), std::string::npos) << j.error().message;
  std::ofstream(file) << "{\"step\":\"teleported\"}\n";
  auto k = Journal::open(file);
  ASSERT_FALSE(k);
  EXPECT_NE(k.error().message.find("journal.jsonl:1: step: unknown 'teleported'"), std::string::npos) << k.error().message;
  fs::remove_all(dir);
}

// Lines a fuzzer found: each is an error naming the line and the field, never a throw or a cast.
TEST(Journal, LinesOfTheWrongShapeAreErrorsNamingLineAndField) {
  const fs::path dir = fresh_dir("shapes");
  const fs::path file = dir / "journal.jsonl";
  const std::pair<const char*, const char*> cases[] = {
      {"1", "journal.jsonl:1: expected an object, found an integer"},
      {"[]", "journal.jsonl:1: expected an object, found array"},
      {"{\"step\":7}", "journal.jsonl:1: step: expected a string, found an integer"},
      {"{\"step\":\"drive_done\",\"station\":\"x\"}", "journal.jsonl:1: station: expected an integer in [-1, 99999], found string"},
      {"{\"step\":\"drive_done\",\"station\":1e300}", "journal.jsonl:1: station: expected an integer in [-1, 99999], found a number"},
      {"{\"step\":\"drive_done\",\"station\":100000}", "journal.jsonl:1: station: 100000 is not in [-1, 99999]"},
      {"{\"step\":\"scan_done\",\"station\":1,\"count\":-3}", "journal.jsonl:1: count: -3 is not in [0, "},
      {"{\"step\":\"scan_done\",\"time_s\":\"now\"}", "journal.jsonl:1: time_s: expected a number, found string"},
      {"{\"step\":\"station_failed\",\"detail\":{}}", "journal.jsonl:1: detail: expected a string, found object"},
      {"{\"step\":\"localised\",\"inclination_x_deg\":1}", "journal.jsonl:1: inclination_y_deg: missing"},
  };
  for (const auto& [line, expected] : cases) {
    std::ofstream(file) << line << "\n";
    auto j = Journal::open(file);
    ASSERT_FALSE(j) << line;
    EXPECT_NE(j.error().message.find(expected), std::string::npos) << line << " -> " << j.error().message;
  }
  fs::remove_all(dir);
}

TEST(SessionLock, ASecondHolderIsRefusedUntilTheFirstLetsGo) {
  const fs::path dir = fresh_dir("lock");
  {
    auto first = SessionLock::acquire(dir);
    ASSERT_TRUE(first) << first.error().message;
    auto second = SessionLock::acquire(dir);
    ASSERT_FALSE(second);
    EXPECT_NE(second.error().message.find("another process (pid " + std::to_string(::getpid()) + ")"), std::string::npos)
        << second.error().message;
  }
  EXPECT_TRUE(SessionLock::acquire(dir));
  fs::remove_all(dir);
}

Result<StationConfig> load_text(const fs::path& dir, const std::string& yaml, const std::string& name = "station.yaml") {
  std::ofstream(dir / name) << yaml;
  return load_station_config(dir / name);
}

TEST(StationConfig, AFullConfigIsRead) {
  const fs::path dir = fresh_dir("config");
  auto c = load_text(dir, R"(scene: site
robot: {can_interface: can0}
rfid: {tcp: {host: 10.0.0.5, port: 10001}}
tls: {modbus: {host: 10.0.0.6, port: 502}}
scanner: {horizontal_step_deg: 0.1, vertical_step_deg: 0.1, vertical_fov_deg: [-45, 90], max_range: 60}
T_base_scanner: [1,0,0,0, 0,1,0,0, 0,0,1,1.5, 0,0,0,1]
start: [1, 2, 90]
plan: [[2, 3], [4, 5, 180]]
retries: {attempts: 5, backoff_initial_s: 0.5, backoff_max_s: 4}
timeouts: {drive_s: 60, settle_s: 1, scan_s: 600, estop_wait_s: 30}
inventory: {rounds_min: 4, period_s: 0.25}
speed: {linear_mps: 0.3, angular_radps: 0.5}
)");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_FALSE(check_complete(*c));
  EXPECT_EQ(c->robot.can_interface, "can0");
  EXPECT_EQ(c->rfid.tcp_host, "10.0.0.5");
  EXPECT_EQ(c->rfid.tcp_port, 10001);
  EXPECT_EQ(c->tls.modbus_port, 502);
  EXPECT_DOUBLE_EQ(c->scanner->horizontal_step_deg, 0.1);
  EXPECT_DOUBLE_EQ(c->scanner->vertical_fov_min_deg, -45.0);
  EXPECT_NEAR(c->T_base_scanner->translation().z(), 1.5, 1e-12);
  ASSERT_EQ(c->plan.size(), 2u);
  EXPECT_TRUE(std::isnan(c->plan[0].z()));
  EXPECT_DOUBLE_EQ(c->plan[1].z(), 180.0);
  EXPECT_EQ(c->retries.attempts, 5);
  EXPECT_EQ(c->retries.backoff.initial.count(), 500);
  EXPECT_EQ(c->timeouts.scan.count(), 600000);
  EXPECT_EQ(c->inventory_rounds_min, 4);
  EXPECT_DOUBLE_EQ(c->max_linear_speed, 0.3);
  fs::remove_all(dir);
}

TEST(StationConfig, IncludeMergesUnderneathAndTheIncluderWins) {
  const fs::path dir = fresh_dir("include");
  std::ofstream(dir / "endpoints.yaml") << "scene: sim\nrobot: {can_bus: /tmp/bus.sock, time_scale: 20}\nrfid: {pty: /dev/pts/9}\n"
                                           "tls: {modbus: {host: 127.0.0.1, port: 40000}}\nplan: [[1, 1]]\n";
  auto c = load_text(dir, "include: endpoints.yaml\nplan: [[2, 2], [3, 3]]\nretries: {attempts: 2}\n");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->robot.can_bus, "/tmp/bus.sock");
  EXPECT_DOUBLE_EQ(c->robot.time_scale, 20.0);
  EXPECT_EQ(c->rfid.serial, "/dev/pts/9");
  EXPECT_EQ(c->plan.size(), 2u);
  EXPECT_EQ(c->retries.attempts, 2);
  fs::remove_all(dir);
}

struct BadConfig {
  const char* name;
  const char* yaml;
  const char* message;  // a part of the error
};

class StationConfigErrors : public ::testing::TestWithParam<BadConfig> {};

TEST_P(StationConfigErrors, NameFileLineAndKey) {
  const fs::path dir = fresh_dir("bad");
  auto c = load_text(dir, GetParam().yaml);
  ASSERT_FALSE(c) << GetParam().yaml;
  EXPECT_NE(c.error().message.find((dir / "station.yaml").string()), std::string::npos) << c.error().message;
  EXPECT_NE(c.error().message.find(GetParam().message), std::string::npos) << c.error().message;
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, StationConfigErrors,
    ::testing::Values(BadConfig{"UnknownKey", "robot: {can_bus: /x}\nrfid: {ttyy: /dev/pts/1}\n", ":2: rfid.ttyy: unknown key (known: baud, pty, serial, tcp, usb)"},
                      BadConfig{"PortOutOfRange", "tls: {modbus: {port: 70000}}\n", ":1: tls.modbus.port: must be 1..65535, not 70000"},
                      BadConfig{"PortMissing", "tls: {modbus: {host: a}}\n", "tls.modbus.port: required key is missing"},
                      BadConfig{"EmptyPlan", "plan: []\n", ":1: plan: expected a non-empty list"},
                      BadConfig{"ShortStation", "plan: [[1, 2], [3]]\n", "plan[1]: expected [x, y] or [x, y, yaw_deg]"},
                      BadConfig{"StationNotANumber", "plan: [[1, x]]\n", "plan[0][1]: expected a number, got 'x'"},
                      BadConfig{"ZeroStep", "scanner: {horizontal_step_deg: 0}\n", "scanner.horizontal_step_deg: must be positive (got 0)"},
                      BadConfig{"FovUpsideDown", "scanner: {vertical_fov_deg: [90, -60]}\n", "needs -90 <= min < max <= 90"},
                      BadConfig{"NotRigid", "T_base_scanner: [2,0,0,0, 0,1,0,0, 0,0,1,1, 0,0,0,1]\n", "T_base_scanner: not a rigid transform"},
                      BadConfig{"NoAttempts", "retries: {attempts: 0}\n", "retries.attempts: must be 1..100, not 0"},
                      BadConfig{"BrokenYaml", "robot: [1, 2\n", "station.yaml:"},
                      BadConfig{"MissingInclude", "include: missing.yaml\n", "missing.yaml: cannot open the station config"},
                      BadConfig{"EmptyFile", "", "the station config is empty"}),
    [](const ::testing::TestParamInfo<BadConfig>& p) { return std::string(p.param.name); });

TEST(StationConfig, AnIncompleteConfigSaysWhatIsMissing) {
  const fs::path dir = fresh_dir("incomplete");
  auto c = load_text(dir, "robot: {can_bus: /tmp/bus.sock}\n");
  ASSERT_TRUE(c) << c.error().message;
  const auto missing = check_complete(*c);
  ASSERT_TRUE(missing);
  for (const char* part : {"rfid.pty/serial, rfid.tcp or rfid.usb", "tls.modbus.port", "plan", "scanner", "T_base_scanner"}) {
    EXPECT_NE(missing->message.find(part), std::string::npos) << missing->message;
  }
  EXPECT_EQ(missing->message.find("robot"), std::string::npos) << missing->message;
  fs::remove_all(dir);
}

// A program the unit would refuse fails every station alike: the config is refused before the
// base moves, naming the file and the limit, instead of each station retrying it.
TEST(StationConfig, AScanProgramTheUnitCannotRunIsRefusedUpFront) {
  const fs::path dir = fresh_dir("bad-program");
  auto c = load_text(dir, R"(robot: {can_interface: can0}
rfid: {tcp: {host: 10.0.0.5, port: 10001}}
tls: {modbus: {host: 10.0.0.6, port: 502}}
scanner: {horizontal_step_deg: 70, vertical_step_deg: 0.1, vertical_fov_deg: [-45, 90], max_range: 60}
T_base_scanner: [1,0,0,0, 0,1,0,0, 0,0,1,1.5, 0,0,0,1]
plan: [[2, 3]]
)");
  ASSERT_TRUE(c) << c.error().message;
  const auto refused = check_complete(*c);
  ASSERT_TRUE(refused);
  EXPECT_NE(refused->message.find("station.yaml: scanner: TLS scan program: horizontal step"), std::string::npos) << refused->message;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tlsbim::acq

namespace tlsbim::acq {
namespace {

constexpr double kTrack = 0.58;

TEST(OdometryAnchor, StraightTravelMovesAlongTheHeading) {
  const OdometryAnchor a{pose_from_xyz_yaw(1.0, 2.0, 0.0, deg_to_rad(90.0)), {1000, 2000}};
  const Pose T = advance(a, {1500, 2500}, kTrack);
  EXPECT_LT((T.translation() - Eigen::Vector3d(1.0, 2.5, 0.0)).norm(), 1e-9);
  EXPECT_NEAR(yaw_of(T), deg_to_rad(90.0), 1e-12);
}

TEST(OdometryAnchor, TurningInPlaceChangesOnlyTheHeading) {
  const OdometryAnchor a{pose_from_xyz_yaw(3.0, -1.0, 0.0, 0.0), {0, 0}};
  const double quarter_mm = 0.5 * M_PI * kTrack / 2.0 * 1000.0;  // each wheel's arc for +90 deg
  const auto d = static_cast<std::int32_t>(std::lround(quarter_mm));
  const Pose T = advance(a, {-d, d}, kTrack);
  EXPECT_LT((T.translation() - Eigen::Vector3d(3.0, -1.0, 0.0)).norm(), 1e-9);
  EXPECT_NEAR(rad_to_deg(yaw_of(T)), 90.0, 0.1);  // to the millimetre of the counters
}

TEST(OdometryAnchor, AnArcEndsOnItsChord) {
  // Quarter circle of radius 1 m to the left: from (0, 0) heading +x to (1, 1) heading +y.
  const OdometryAnchor a{Pose::Identity(), {0, 0}};
  const double left = 0.5 * M_PI * (1.0 - kTrack / 2.0), right = 0.5 * M_PI * (1.0 + kTrack / 2.0);
  const Pose T = advance(a, {static_cast<std::int32_t>(std::lround(left * 1000)), static_cast<std::int32_t>(std::lround(right * 1000))}, kTrack);
  EXPECT_NEAR(rad_to_deg(yaw_of(T)), 90.0, 0.1);
  // One arc step puts the end at the chord length (2 sin(45 deg) = 1.414) along 45 deg; the
  // true end is (1, 1), which the chord of an arc length pi/2 misses by 11 %: why the session
  // refreshes the anchor at the 0x311 rate while the base moves.
  EXPECT_NEAR(T.translation().x(), T.translation().y(), 1e-3);
}

TEST(OdometryAnchor, CountersThatWrapStillGiveTheTravel) {
  const OdometryAnchor a{Pose::Identity(), {2147483000, 2147483000}};
  const Pose T = advance(a, {-2147483296, -2147483296}, kTrack);  // +1000 mm through the wrap
  EXPECT_NEAR(T.translation().x(), 1.0, 1e-9);
}

TEST(OdometryAnchor, TheFileHoldsTheLastRecordWhole) {
  const auto dir = std::filesystem::temp_directory_path() / ("tlsbim-anchor-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  AnchorFile file(dir / "robot_pose.json");
  EXPECT_FALSE(file.read());
  ASSERT_TRUE(file.write({pose_from_xyz_yaw(10.0, 20.0, 0.0, 1.0), {123456, -654321}}));
  ASSERT_TRUE(file.write({pose_from_xyz_yaw(1.5, 2.5, 0.0, -0.5), {7, 8}}));  // a shorter record over a longer one
  auto a = AnchorFile(dir / "robot_pose.json").read();
  ASSERT_TRUE(a);
  EXPECT_LT((a->T_world_base.translation() - Eigen::Vector3d(1.5, 2.5, 0.0)).norm(), 1e-12);
  EXPECT_NEAR(yaw_of(a->T_world_base), -0.5, 1e-12);
  EXPECT_EQ(a->odometer.left_mm, 7);
  EXPECT_EQ(a->odometer.right_mm, 8);
  // A counter outside int32 (or not an integer) makes the file unreadable, not a wrapped cast.
  for (const char* bad : {"1e300", "2147483648", "\"7\"", "7.5"}) {
    std::ofstream(dir / "robot_pose.json") << R"({"T_world_base":[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1],"left_mm":)" << bad << R"(,"right_mm":0})";
    EXPECT_FALSE(AnchorFile(dir / "robot_pose.json").read()) << bad;
  }
  std::ofstream(dir / "robot_pose.json") << "[1]";
  EXPECT_FALSE(AnchorFile(dir / "robot_pose.json").read());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace tlsbim::acq

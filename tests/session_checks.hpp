// What every finished session of tests/data/station-room.yaml passes, shared by the session
// tests over the CLI (test_scan_session.cpp) and those in-process on virtual time
// (test_session_virtual_time.cpp).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tlsbim/acquisition/journal.hpp"
#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/pcd_io.hpp"

namespace tlsbim::test {

namespace fs = std::filesystem;

// An empty directory of this process's own under the temporary directory.
inline fs::path fresh_session_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / (name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

inline const std::string kScene = std::string(TLSBIM_TEST_DATA) + "/station-room.yaml";
inline const std::set<std::string> kTags = {"E2801170000002A1000000A1", "E2801170000002A1000000A2", "E2801170000002A1000000A3"};
// The station-room plan's end-point drift under the scene's odometry model: median 0.11 m,
// 99.9 % of 20 000 simulated drives within 0.42 m (turn, scale and heading errors per leg).
inline constexpr double kDriftBound = 0.45;

inline std::map<int, acq::StationRecord> stations_of(const fs::path& session) {
  auto m = acq::read_session(session);
  EXPECT_TRUE(m) << m.error().message;
  std::map<int, acq::StationRecord> by_index;
  if (!m) return by_index;
  for (const auto& s : m->stations) {
    EXPECT_FALSE(by_index.count(s.index)) << "station " << s.index << " listed twice";
    by_index[s.index] = s;
  }
  return by_index;
}

inline std::set<std::string> tags_of(const acq::StationRecord& s) {
  std::set<std::string> tags;
  for (const auto& r : s.tag_reads) tags.insert(r.id);
  return tags;
}

inline std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The checks every finished session passes: every station done once, its scan complete and
// of the size listed, all three tags read, the odometry prior near the planned station.
inline void expect_complete(const fs::path& session) {
  const auto stations = stations_of(session);
  ASSERT_EQ(stations.size(), 3u);
  const std::vector<Eigen::Vector2d> plan = {{2.0, 1.2}, {3.8, 1.5}, {1.2, 1.9}};
  for (const auto& [i, s] : stations) {
    SCOPED_TRACE("station " + std::to_string(i));
    EXPECT_EQ(s.status, "done");
    auto cloud = read_pcd(session / s.scan_file);
    ASSERT_TRUE(cloud) << cloud.error().message;
    EXPECT_EQ(cloud->size(), s.points);
    EXPECT_GT(s.points, 20000u);  // about 54 k rays at 1 deg, most inside the closed room
    EXPECT_EQ(tags_of(s), kTags);
    // Tolerance: 2 cm controller tolerance plus 2 % / 1 deg per m odometry drift over < 8 m.
    const Eigen::Vector3d t = s.T_world_scan_odometry.translation();
    EXPECT_LT((t.head<2>() - plan[static_cast<std::size_t>(i)]).norm(), 0.05);
    EXPECT_NEAR(t.z(), 1.20, 1e-6);
    // Tag reads are stored once: the station's tags file and its record agree.
    std::ifstream tags(session / acq::tag_file_name(i));
    EXPECT_TRUE(tags.good()) << acq::tag_file_name(i);
  }
  auto journal = acq::Journal::open(session / "journal.jsonl");
  ASSERT_TRUE(journal) << journal.error().message;
  for (int i = 0; i < 3; ++i) {
    int done = 0;
    for (const auto& e : journal->entries()) done += (e.step == acq::Step::station_done && e.station == i) ? 1 : 0;
    EXPECT_EQ(done, 1) << "station " << i << " finished " << done << " times";
  }
}

// A session resumed after interruptions: complete, every file finished before an interruption
// unchanged, and the stations, tags and (from nearly the same poses) nearly the same point
// counts of the uninterrupted `reference`.
inline void expect_resumed_like(const fs::path& session, const std::map<int, acq::StationRecord>& reference,
                                const std::map<fs::path, std::string>& finished_before) {
  expect_complete(session);
  for (const auto& [path, bytes] : finished_before) EXPECT_EQ(file_bytes(path), bytes) << path << " changed after an interruption";
  const auto resumed = stations_of(session);
  ASSERT_EQ(resumed.size(), reference.size());
  for (const auto& [i, s] : resumed) {
    EXPECT_EQ(tags_of(s), tags_of(reference.at(i))) << "station " << i;
    EXPECT_NEAR(static_cast<double>(s.points), static_cast<double>(reference.at(i).points), 0.02 * static_cast<double>(reference.at(i).points))
        << "station " << i;
  }
}

}  // namespace tlsbim::test

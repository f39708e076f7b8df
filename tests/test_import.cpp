// tlsbim import (issue 11): scan files into a session that read_session (and so register and
// model) takes; the session directory appears only complete; units, empty scans, duplicate
// indices and wrong point counts are refused with the file and the reason.
#include <functional>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tlsbim/acquisition/import.hpp"
#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/e57_io.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/point_file.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("tlsbim-import-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A room-scale scan: a 6 x 4 x 2.7 m box around the scanner, in `scale` units per metre.
PointCloud room_scan(double scale, std::size_t n = 4000) {
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i);
    const double x = -3.0 + 6.0 * std::fmod(t * 0.618, 1.0), y = -2.0 + 4.0 * std::fmod(t * 0.414, 1.0);
    const Eigen::Vector3d p = i % 3 == 0 ? Eigen::Vector3d(x, y, -1.5) : i % 3 == 1 ? Eigen::Vector3d(x, 2.0, -1.5 + 2.7 * std::fmod(t * 0.3, 1.0))
                                                                                : Eigen::Vector3d(3.0, y, -1.5 + 2.7 * std::fmod(t * 0.7, 1.0));
    c.push_back((p * scale).cast<float>(), 0.4f);
  }
  return c;
}

std::vector<std::string> files_in(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  return out;
}

TEST(Import, AnE57WithThreeScansBecomesThreeStationsWithTheirPoses) {
  const fs::path dir = temp_dir("e57");
  const std::vector<PointCloud> clouds = {room_scan(1.0), room_scan(1.0, 3000), room_scan(1.0, 2000)};
  const std::vector<Pose> poses = {Pose::Identity(), pose_from_xyz_yaw(2.0, 1.0, 0.0, 0.5), pose_from_xyz_yaw(-1.0, 3.0, 0.0, -1.0)};
  std::vector<E57WriteScan> scans;
  for (std::size_t k = 0; k < 3; ++k) scans.push_back({"S" + std::to_string(k), &clouds[k], poses[k], nullptr});
  ASSERT_TRUE(write_e57(dir / "site.e57", scans).ok());
  ASSERT_TRUE(write_pcd(dir / "extra.pcd", room_scan(1.0, 1000)).ok());

  auto report = acq::import_scans({dir / "site.e57", dir / "extra.pcd"}, dir / "session", {});
  ASSERT_TRUE(report.ok()) << report.error().message;
  ASSERT_EQ(report->stations.size(), 4u);
  auto manifest = acq::read_session(dir / "session");
  ASSERT_TRUE(manifest.ok()) << manifest.error().message;
  EXPECT_EQ(manifest->acquisition, "import");
  EXPECT_TRUE(manifest->scene.empty());
  EXPECT_FALSE(manifest->scanner.has_value());
  ASSERT_EQ(manifest->stations.size(), 4u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(manifest->stations[k].points, clouds[k].size());
    EXPECT_LT((manifest->stations[k].T_world_scan_odometry.matrix() - poses[k].matrix()).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_NE(manifest->stations[k].source.find("scan " + std::to_string(k) + " 'S" + std::to_string(k) + "'"), std::string::npos);
    auto cloud = read_pcd(dir / "session" / manifest->stations[k].scan_file);
    ASSERT_TRUE(cloud.ok());
    EXPECT_EQ(cloud->points[17], clouds[k].points[17]);
  }
  EXPECT_TRUE(manifest->stations[3].T_world_scan_odometry.isApprox(Pose::Identity()));  // a PCD without VIEWPOINT
  // Nothing but the session is left beside it.
  const auto names = files_in(dir);
  EXPECT_EQ(std::count_if(names.begin(), names.end(), [](const std::string& n) { return n.find("partial") != std::string::npos; }), 0);

  acq::ImportOptions identity;
  identity.prior = acq::ImportPrior::identity;
  auto again = acq::import_scans({dir / "site.e57"}, dir / "session-identity", identity);
  ASSERT_TRUE(again.ok());
  auto m2 = acq::read_session(dir / "session-identity");
  ASSERT_TRUE(m2.ok());
  EXPECT_TRUE(m2->stations[1].T_world_scan_odometry.isApprox(Pose::Identity()));
}

TEST(Import, MillimetresAreDetectedAndTheUnitsOptionReadsThem) {
  const fs::path dir = temp_dir("mm");
  ASSERT_TRUE(write_pcd(dir / "mm.pcd", room_scan(1000.0)).ok());
  auto refused = acq::import_scans({dir / "mm.pcd"}, dir / "session", {});
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("mm.pcd"), std::string::npos) << refused.error().message;
  EXPECT_NE(refused.error().message.find("--units mm"), std::string::npos) << refused.error().message;
  EXPECT_FALSE(fs::exists(dir / "session"));
  acq::ImportOptions mm;
  mm.scale_to_m = *acq::parse_units("mm");
  auto report = acq::import_scans({dir / "mm.pcd"}, dir / "session", mm);
  ASSERT_TRUE(report.ok()) << report.error().message;
  EXPECT_NEAR(report->stations[0].median_range_m, 2.5, 1.5);
  EXPECT_FALSE(acq::parse_units("furlong").ok());
}

TEST(Import, AFailureHalfWayLeavesNoSessionAndNothingBehind) {
  const fs::path dir = temp_dir("half");
  ASSERT_TRUE(write_pcd(dir / "good.pcd", room_scan(1.0)).ok());
  std::ofstream(dir / "bad.ply") << "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n";
  auto r = acq::import_scans({dir / "good.pcd", dir / "bad.ply"}, dir / "session", {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("bad.ply"), std::string::npos) << r.error().message;
  EXPECT_FALSE(fs::exists(dir / "session"));
  EXPECT_EQ(files_in(dir).size(), 2u);
  // An existing directory is never overwritten; a missing file is named.
  fs::create_directories(dir / "taken");
  EXPECT_FALSE(acq::import_scans({dir / "good.pcd"}, dir / "taken", {}).ok());
  auto missing = acq::import_scans({dir / "nope.e57"}, dir / "s2", {});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("nope.e57"), std::string::npos);
}

TEST(Import, AScanWithNoValidPointIsRefused) {
  const fs::path dir = temp_dir("novalid");
  PointCloud c = room_scan(1.0, 100);
  std::vector<char> invalid(c.size(), 1);
  ASSERT_TRUE(write_e57(dir / "void.e57", {{"void", &c, Pose::Identity(), &invalid}}, E57WriteOptions{E57Coordinates::cartesian_float, 1e-4, false, true}).ok());
  auto r = acq::import_scans({dir / "void.e57"}, dir / "session", {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("no valid point (100 records, 100 flagged invalid"), std::string::npos) << r.error().message;
}

// read_session checks what a hand-written manifest gets wrong.
TEST(SessionManifest, PointsAreVerifiedAndDuplicateIndicesRefused) {
  const fs::path dir = temp_dir("manifest");
  ASSERT_TRUE(acq::import_scans({}, dir / "none", {}).ok() == false);
  ASSERT_TRUE(write_pcd(dir / "a.pcd", room_scan(1.0, 500)).ok());
  ASSERT_TRUE(acq::import_scans({dir / "a.pcd", dir / "a.pcd"}, dir / "s", {}).ok());
  auto doc = read_json(dir / "s" / "session.json");
  ASSERT_TRUE(doc.ok());
  nlohmann::json wrong_points = *doc;
  wrong_points["stations"][1]["points"] = 5;
  ASSERT_TRUE(write_json(dir / "s" / "session.json", wrong_points).ok());
  auto m = acq::read_session(dir / "s");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().message.find("stations[1].points: the manifest says 5"), std::string::npos) << m.error().message;
  EXPECT_NE(m.error().message.find("holds 500"), std::string::npos) << m.error().message;
  nlohmann::json duplicate = *doc;
  duplicate["stations"][1]["index"] = 0;
  ASSERT_TRUE(write_json(dir / "s" / "session.json", duplicate).ok());
  m = acq::read_session(dir / "s");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().message.find("station index 0 appears twice"), std::string::npos) << m.error().message;
  nlohmann::json no_scene = *doc;
  no_scene.erase("scene");
  ASSERT_TRUE(write_json(dir / "s" / "session.json", no_scene).ok());
  EXPECT_FALSE(acq::read_session(dir / "s").ok());
  // Wrong types are errors naming the key, never a json exception (found by a fuzzer).
  const auto refused = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& expected) {
    nlohmann::json j = *doc;
    edit(j);
    ASSERT_TRUE(write_json(dir / "s" / "session.json", j).ok());
    auto r = acq::read_session(dir / "s");
    ASSERT_FALSE(r.ok()) << j.dump();
    EXPECT_NE(r.error().message.find(expected), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.find("json.exception"), std::string::npos) << r.error().message;
  };
  refused([](nlohmann::json& j) { j["stations"][0]["index"] = 1e300; }, "stations[0].index: expected an integer in [0, 99999], found a number");
  refused([](nlohmann::json& j) { j["stations"][0]["failure"] = 3; }, "stations[0].failure: expected a string, found an integer");
  refused([](nlohmann::json& j) { j["stations"][0]["attempts"] = "two"; }, "stations[0].attempts: expected an integer");
  refused([](nlohmann::json& j) { j["stations"][1] = 7; }, "stations[1]: expected an object, found an integer");
  refused([](nlohmann::json& j) { j["stations"][0]["tag_reads"] = {{{"tag", "E200"}}}; }, "stations[0].tag_reads[0].rssi_dbm: missing");
  refused([](nlohmann::json& j) { j["stations"][0]["tag_reads"] = {5}; }, "stations[0].tag_reads[0]: expected an object");
  refused([](nlohmann::json& j) { j["plan"] = {{1.0, "north"}}; }, "session.json.plan[0]: expected [x, y] or [x, y, z]");
  refused([](nlohmann::json& j) { j["seed"] = -1; }, "session.json.seed: expected an unsigned 64-bit integer");
  refused([](nlohmann::json& j) { j["scene"] = nullptr; }, "session.json.scene: missing (expected a string)");
  refused([](nlohmann::json& j) { j = nlohmann::json::array(); }, "session.json: expected an object, found array");
}

// One tag-read type from the driver to the files (issue 15): every field comes back as written,
// in tags/NNN.json and in session.json; a read that lost its RSSI is refused by name.
TEST(SessionManifest, TagReadsComeBackFieldForField) {
  const fs::path dir = temp_dir("tags");
  acq::SessionManifest manifest;
  manifest.scene = "own site";
  auto writer = acq::SessionWriter::create(dir / "s", manifest);
  ASSERT_TRUE(writer.ok()) << writer.error().message;
  const std::vector<acq::TagRead> reads = {
      {.id = "E2801160600002084E1B2C3D", .tr_type = 0x84, .rssi_dbm = -61.0, .antenna = 2, .time_s = 12.5},
      {.id = "3000ABCD", .tr_type = 0x03, .rssi_dbm = -48.0, .antenna = 0, .time_s = 13.0}};
  ASSERT_TRUE(writer->write_tags(0, reads).ok());
  const PointCloud scan = room_scan(1.0, 300);
  ASSERT_TRUE(writer->write_scan(0, scan).ok());
  acq::StationRecord record;
  record.index = 0;
  record.scan_file = "scans/000.pcd";
  record.points = scan.size();
  record.tag_reads = reads;
  ASSERT_TRUE(writer->put_station(record).ok());
  auto from_tags = writer->read_tags(0);
  ASSERT_TRUE(from_tags.ok()) << from_tags.error().message;
  auto from_manifest = acq::read_session(dir / "s");
  ASSERT_TRUE(from_manifest.ok()) << from_manifest.error().message;
  for (const auto* back : {&*from_tags, &from_manifest->stations.at(0).tag_reads}) {
    ASSERT_EQ(back->size(), reads.size());
    for (std::size_t k = 0; k < reads.size(); ++k) {
      EXPECT_EQ((*back)[k].id, reads[k].id);
      EXPECT_EQ((*back)[k].tr_type, reads[k].tr_type);
      EXPECT_EQ((*back)[k].rssi_dbm, reads[k].rssi_dbm);
      EXPECT_EQ((*back)[k].antenna, reads[k].antenna);
      EXPECT_EQ((*back)[k].time_s, reads[k].time_s);
    }
  }
  std::vector<acq::TagRead> no_rssi = reads;
  no_rssi[1].rssi_dbm.reset();
  ASSERT_TRUE(writer->write_tags(1, no_rssi).ok());
  auto refused = writer->read_tags(1);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("tag_reads[1].rssi_dbm: missing"), std::string::npos) << refused.error().message;
}

}  // namespace
}  // namespace tlsbim

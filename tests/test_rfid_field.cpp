// The RFID field model: walls crossed, detection probability and RSSI, determinism.
#include <gtest/gtest.h>

#include <cmath>

#include "rfid_test_scene.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/simulators/rfid/rfid_field.hpp"

namespace tlsbim::sim {
namespace {

const TagLink& link_of(const std::vector<TagLink>& links, const std::string& tag) {
  for (const auto& l : links) {
    if (l.tag == tag) return l;
  }
  ADD_FAILURE() << "no link for " << tag;
  static TagLink none;
  return none;
}

TEST(RfidField, SceneParses) { EXPECT_EQ(rfid_test::scene().furniture.size(), 5u + rfid_test::kGridTags); }

TEST(RfidField, CountsWallsNotFaces) {
  RfidField field(rfid_test::scene());
  EXPECT_EQ(field.walls_crossed({1.0, 3.0, 0.8}, {2.0, 3.0, 0.8}), 0);  // same room
  EXPECT_EQ(field.walls_crossed({4.5, 3.0, 0.8}, {6.0, 3.0, 0.8}), 1);  // the shared wall: two faces, one wall
  EXPECT_EQ(field.walls_crossed({4.5, 1.6, 0.8}, {6.0, 1.6, 0.8}), 0);  // through the open door D1
  EXPECT_EQ(field.walls_crossed({4.5, 1.6, 2.3}, {6.0, 1.6, 2.3}), 1);  // above the door's head
  EXPECT_EQ(field.walls_crossed({1.0, 1.0, 0.8}, {-1.0, 1.0, 0.8}), 1);  // exterior wall
}

TEST(RfidField, NearTagsCertainFarAndWalledTagsNot) {
  RfidFieldConfig cfg;
  cfg.detection_softness_m = 0.1;
  RfidField field(rfid_test::scene(), cfg);
  const auto links = field.links(pose_from_xyz_yaw(1.5, 2.0, 0.0, 0.0));
  EXPECT_GT(link_of(links, rfid_test::kTable).detection_probability, 0.999);
  EXPECT_GT(link_of(links, rfid_test::kChair).detection_probability, 0.999);
  EXPECT_LT(link_of(links, rfid_test::kFarBasket).detection_probability, 1e-3);
  EXPECT_LT(link_of(links, rfid_test::kBehindWall).detection_probability, 1e-6);
  EXPECT_EQ(link_of(links, rfid_test::kBehindWall).walls, 1);
}

TEST(RfidField, WallCostsItsAttenuationInRssiAndRange) {
  RfidFieldConfig cfg;
  RfidField field(rfid_test::scene(), cfg);
  const auto links = field.links(pose_from_xyz_yaw(4.82, 3.6, 0.0, 0.0));
  const auto& bw = link_of(links, rfid_test::kBehindWall);
  ASSERT_EQ(bw.walls, 1);
  const double free_space = cfg.rssi_at_1m_dbm - 10.0 * cfg.path_loss_exponent * std::log10(bw.distance);
  EXPECT_NEAR(bw.mean_rssi_dbm, free_space - 12.0, 1e-9);
  EXPECT_NEAR(bw.effective_distance, bw.distance * std::pow(10.0, 12.0 / 20.0), 1e-9);
  EXPECT_GT(bw.detection_probability, 0.05);  // the next room's tag: sometimes read
  EXPECT_LT(bw.detection_probability, 0.95);
}

TEST(RfidField, ProbabilityFallsWithDistance) {
  RfidField field(rfid_test::scene());
  double last = 2.0;
  for (double x = 1.2; x <= 4.6; x += 0.2) {
    const double p = link_of(field.links(pose_from_xyz_yaw(x, 3.0, 0.0, 0.0)), rfid_test::kTable).detection_probability;
    EXPECT_LE(p, last) << x;
    last = p;
  }
}

TEST(RfidField, DeterministicPerSeedAndRound) {
  RfidField field(rfid_test::scene());
  const auto T = pose_from_xyz_yaw(4.82, 3.6, 0.0, 0.0);
  const auto a = field.read(T, 3), b = field.read(T, 3);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].tag, b[i].tag);
    EXPECT_EQ(a[i].rssi_dbm, b[i].rssi_dbm);
  }
  int reads = 0;
  for (std::uint64_t round = 0; round < 60; ++round) {
    for (const auto& o : field.read(T, round)) reads += o.tag == rfid_test::kBehindWall;
  }
  EXPECT_GT(reads, 0);
  EXPECT_LT(reads, 60);
}

}  // namespace
}  // namespace tlsbim::sim

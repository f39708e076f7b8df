#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/common/pose_json.hpp"

namespace tlsbim {
namespace {

TEST(Pose, XyzYawRoundTrip) {
  const Pose T_world_scan = pose_from_xyz_yaw(1.0, -2.0, 1.5, deg_to_rad(30.0));
  EXPECT_NEAR(rad_to_deg(yaw_of(T_world_scan)), 30.0, 1e-12);
  const Eigen::Vector3d p_world = T_world_scan * Eigen::Vector3d(1.0, 0.0, 0.0);
  EXPECT_NEAR(p_world.x(), 1.0 + std::cos(deg_to_rad(30.0)), 1e-12);
  EXPECT_NEAR(p_world.y(), -2.0 + std::sin(deg_to_rad(30.0)), 1e-12);
  EXPECT_NEAR(p_world.z(), 1.5, 1e-12);
}

TEST(Pose, RowMajorRoundTrip) {
  const Pose T = pose_from_xyz_yaw(3.0, 4.0, 5.0, 1.0);
  const auto m = to_row_major(T);
  EXPECT_DOUBLE_EQ(m[3], 3.0);
  EXPECT_DOUBLE_EQ(m[7], 4.0);
  EXPECT_DOUBLE_EQ(m[11], 5.0);
  EXPECT_DOUBLE_EQ(m[15], 1.0);
  EXPECT_TRUE(from_row_major(m).isApprox(T, 1e-15));
}

TEST(Pose, RotationAngleBetween) {
  const Pose a = pose_from_xyz_yaw(0, 0, 0, 0.1), b = pose_from_xyz_yaw(5, 0, 0, 0.35);
  EXPECT_NEAR(rotation_angle_between(a, b), 0.25, 1e-12);
}

TEST(Pose, WrapAngle) {
  EXPECT_NEAR(wrap_angle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrap_angle(-M_PI / 2 - 4 * M_PI), -M_PI / 2, 1e-12);
  EXPECT_NEAR(wrap_angle(0.5), 0.5, 1e-15);
}

TEST(PoseJson, RejectsWhatIsNotARigidTransform) {
  const Pose T = pose_from_xyz_yaw(1, 2, 3, 0.4);
  nlohmann::json doc = {{"T_world_scan", pose_to_json(T)}};
  auto back = pose_from_json(doc, "T_world_scan", "poses.json stations[0]");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(back->isApprox(T, 1e-15));

  doc["T_world_scan"][0] = 2.0;  // scaled rotation
  back = pose_from_json(doc, "T_world_scan", "poses.json stations[0]");
  ASSERT_FALSE(back.ok());
  EXPECT_EQ(back.error().message, "poses.json stations[0].T_world_scan: not a rigid transform");

  doc["T_world_scan"] = {1, 2, 3};
  back = pose_from_json(doc, "T_world_scan", "x");
  ASSERT_FALSE(back.ok());
  EXPECT_NE(back.error().message.find("expected 16 numbers"), std::string::npos);
  EXPECT_FALSE(pose_from_json(doc, "T_missing", "x").ok());
}

}  // namespace
}  // namespace tlsbim

#include <gtest/gtest.h>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scene_loader.hpp"

namespace tlsbim::sim {
namespace {

const char* kCorridor = R"(scene: corridor
robot: {start: [1, 1, 0], odometry_drift: {distance_pct: 2.0, yaw_deg_per_m: 1.0}}
rooms:
  - {id: c, floor: 0, ceiling: 2.5, outline: [[0,0], [30,0], [30,2], [0,2]]}
stations: [[5, 1], [10, 1], [15, 1, 90], [20, 1], [25, 1]]
)";

TEST(Odometry, TrueStationPosesFollowThePlan) {
  auto scene = parse_scene(kCorridor, "corridor");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  const StationPoses poses = plan_station_poses(scene.value(), 1);
  ASSERT_EQ(poses.T_world_base_true.size(), 5u);
  EXPECT_NEAR(poses.path_length_m, 24.0, 1e-9);
  EXPECT_NEAR(poses.T_world_base_true[1].translation().x(), 10.0, 1e-12);
  EXPECT_NEAR(yaw_of(poses.T_world_base_true[1]), 0.0, 1e-12);            // heading of arrival
  EXPECT_NEAR(rad_to_deg(yaw_of(poses.T_world_base_true[2])), 90.0, 1e-9);  // the plan's yaw
}

TEST(Odometry, DriftGrowsWithDistanceAndVanishesWithoutIt) {
  auto scene = parse_scene(kCorridor, "corridor");
  ASSERT_TRUE(scene.ok());
  // Average over seeds: the error at the last station far exceeds the first one.
  double first = 0, last = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    const StationPoses p = plan_station_poses(scene.value(), seed);
    first += (p.T_world_base_odometry[0].translation() - p.T_world_base_true[0].translation()).norm();
    last += (p.T_world_base_odometry[4].translation() - p.T_world_base_true[4].translation()).norm();
  }
  EXPECT_GT(last, 3 * first);
  EXPECT_GT(last / 40, 0.1);  // 1 deg/m of heading error over 24 m moves the end by decimetres

  Scene exact = scene.value();
  exact.robot.odometry_drift = {0.0, 0.0};
  const StationPoses p = plan_station_poses(exact, 3);
  for (std::size_t i = 0; i < p.T_world_base_true.size(); ++i) {
    EXPECT_TRUE(p.T_world_base_odometry[i].isApprox(p.T_world_base_true[i], 1e-12));
  }
}

TEST(Odometry, SameSeedSamePriors) {
  auto scene = parse_scene(kCorridor, "corridor");
  ASSERT_TRUE(scene.ok());
  const auto a = plan_station_poses(scene.value(), 8), b = plan_station_poses(scene.value(), 8);
  for (std::size_t i = 0; i < a.T_world_base_odometry.size(); ++i) {
    EXPECT_TRUE(a.T_world_base_odometry[i].isApprox(b.T_world_base_odometry[i], 0.0));
  }
}

}  // namespace
}  // namespace tlsbim::sim

// Chairs' leg patterns (issue 13, seed 002): leg spots found in a slice, the discrete pattern
// matched by its pairwise distances to a known pose, the star by cross-correlation to its yaw —
// on patterns written for the test, with missing legs, clutter spots and noise.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "tlsbim/furniture/leg_patterns.hpp"

namespace tlsbim {
namespace {

using V2 = Eigen::Vector2d;

// The outline of a square leg of side `leg` around `c`, sampled every `step` (a scan sees its sides).
void add_leg(std::vector<V2>& out, const V2& c, double leg, double step, std::mt19937& rng, double noise) {
  std::normal_distribution<double> n(0.0, noise);
  for (double s = -leg / 2; s <= leg / 2 + 1e-9; s += step) {
    for (const V2& p : {V2(s, -leg / 2), V2(s, leg / 2), V2(-leg / 2, s), V2(leg / 2, s)}) out.push_back(c + p + V2(n(rng), n(rng)));
  }
}

Eigen::Vector2d place(const V2& p, const V2& t, double yaw) { return Eigen::Rotation2Dd(yaw) * p + t; }

double yaw_error(double a, double b, int fold) {
  const double period = 2 * M_PI / fold;
  double d = std::fmod(std::abs(a - b), period);
  return std::min(d, period - d);
}

TEST(LegPatterns, FindsOneSpotPerLeg) {
  std::mt19937 rng(1);
  std::vector<V2> points;
  for (const V2& c : {V2(0.2, 0.2), V2(-0.2, 0.2), V2(-0.2, -0.2), V2(0.2, -0.2)}) add_leg(points, c, 0.035, 0.005, rng, 0.0);
  const auto spots = furn::find_spots(points, 0.02, 0.08);
  ASSERT_EQ(spots.size(), 4u);
  for (const auto& s : spots) {
    EXPECT_NEAR(std::abs(s.centre.x()), 0.2, 0.005);
    EXPECT_NEAR(std::abs(s.centre.y()), 0.2, 0.005);
    EXPECT_NEAR(s.extent, 0.035, 0.01);  // the middle 80 % of its points
  }
  EXPECT_TRUE(furn::find_spots(points, 0.02, 0.02).empty());  // all larger than 2 cm
}

struct Case {
  const char* name;
  double noise;      // m
  int legs_seen;     // of 4
  int clutter;       // random spots around
};

class DiscretePattern : public ::testing::TestWithParam<Case> {};

TEST_P(DiscretePattern, RecoversTheChairsPose) {
  const Case& k = GetParam();
  std::mt19937 rng(7);
  // A rectangular layout (0.40 x 0.36 m): the distances tell length from width.
  const std::vector<V2> model = {{0.20, 0.18}, {-0.20, 0.18}, {-0.20, -0.18}, {0.20, -0.18}};
  const V2 t(3.1, 1.7);
  const double yaw = 0.7;
  std::vector<V2> points;
  for (int i = 0; i < k.legs_seen; ++i) add_leg(points, place(model[static_cast<std::size_t>(i)], t, yaw), 0.035, 0.008, rng, k.noise);
  std::uniform_real_distribution<double> u(0.0, 6.0);
  for (int i = 0; i < k.clutter; ++i) add_leg(points, V2(u(rng), u(rng)), 0.03, 0.008, rng, k.noise);
  const auto spots = furn::find_spots(points, 0.02, 0.035 + 3 * 0.02);
  const auto poses = furn::match_leg_pattern(model, spots, 0.02, 3);
  ASSERT_FALSE(poses.empty());
  const auto& best = poses.front();
  EXPECT_GE(best.matched, k.legs_seen == 4 ? 4 : 3);
  EXPECT_LT((best.centre - t).norm(), 0.02) << best.centre.transpose();
  EXPECT_LT(yaw_error(best.yaw, yaw, 2) * 180 / M_PI, 3.0) << best.yaw;  // the layout is 2-fold symmetric
}

INSTANTIATE_TEST_SUITE_P(Cases, DiscretePattern,
                         ::testing::Values(Case{"clean", 0.0, 4, 0}, Case{"noisy_10mm", 0.010, 4, 0}, Case{"one_leg_hidden", 0.003, 3, 0},
                                           Case{"among_clutter", 0.003, 4, 40}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(LegPatterns, TooFewLegsOrWrongDistancesAreNoChair) {
  const std::vector<V2> model = {{0.20, 0.18}, {-0.20, 0.18}, {-0.20, -0.18}, {0.20, -0.18}};
  std::vector<furn::Spot> two = {{V2(0, 0), 0.03, 10}, {V2(0.4, 0), 0.03, 10}};
  EXPECT_TRUE(furn::match_leg_pattern(model, two, 0.02, 3).empty());
  std::vector<furn::Spot> wrong = {{V2(0, 0), 0.03, 10}, {V2(0.7, 0), 0.03, 10}, {V2(0.7, 0.7), 0.03, 10}, {V2(0, 0.7), 0.03, 10}};
  EXPECT_TRUE(furn::match_leg_pattern(model, wrong, 0.02, 3).empty());
}

// A five-arm star: arms 0.30 m, 4 cm wide, seen as points on their upper faces.
std::vector<V2> star(const V2& t, double yaw, double step, double noise, std::mt19937& rng, int arms_seen = 5) {
  std::normal_distribution<double> n(0.0, noise);
  std::vector<V2> out;
  for (int a = 0; a < arms_seen; ++a) {
    const double angle = yaw + 2 * M_PI * a / 5;
    for (double r = 0.03; r <= 0.30; r += step) {
      for (double w = -0.02; w <= 0.02 + 1e-9; w += step) out.push_back(place(V2(r, w), t, angle) + V2(n(rng), n(rng)));
    }
  }
  return out;
}

TEST(LegPatterns, StarYawByCrossCorrelation) {
  std::mt19937 rng(3);
  const std::vector<V2> model = star(V2::Zero(), 0.0, 0.005, 0.0, rng);
  for (const double yaw_deg : {0.0, 17.0, 40.0, 65.0}) {
    for (const int arms_seen : {5, 3}) {
      const V2 t(2.0, -1.0);
      const std::vector<V2> cloud = star(t, yaw_deg * M_PI / 180, 0.01, 0.004, rng, arms_seen);
      const furn::PatternPose pose = furn::match_star_pattern(model, cloud, t + V2(0.06, -0.04), 0.15, 0.015, 5);
      EXPECT_LT((pose.centre - t).norm(), 0.02) << yaw_deg << " deg, " << arms_seen << " arms: " << pose.centre.transpose();
      EXPECT_LT(yaw_error(pose.yaw, yaw_deg * M_PI / 180, 5) * 180 / M_PI, 3.0) << yaw_deg << " deg, " << arms_seen << " arms";
      EXPECT_LT(pose.score, 0.5);
    }
  }
}

}  // namespace
}  // namespace tlsbim

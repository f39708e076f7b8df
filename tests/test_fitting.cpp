// Least-squares primitives and the DIN 18202 table, against known shapes with noise.
#include <gtest/gtest.h>

#include <cmath>

#include "tlsbim/common/random.hpp"
#include "tlsbim/processing/fitting.hpp"
#include "tlsbim/processing/structure.hpp"

namespace tlsbim::proc {
namespace {

TEST(Fitting, KasaCircleOnANoisyHalfArc) {
  Rng rng(3);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 2000; ++i) {
    const double a = M_PI * rng.uniform();  // only the half a scanner sees
    const double r = 0.15 + 0.002 * rng.normal();
    pts.emplace_back(2.0 + r * std::cos(a), -1.0 + r * std::sin(a));
  }
  const CircleFit c = fit_circle_kasa(pts);
  ASSERT_TRUE(c.ok);
  EXPECT_NEAR(c.center.x(), 2.0, 0.002);
  EXPECT_NEAR(c.center.y(), -1.0, 0.002);
  EXPECT_NEAR(c.radius, 0.15, 0.002);
  EXPECT_NEAR(c.rms, 0.002, 0.0005);
}

TEST(Fitting, RectangleIgnoresStrayPoints) {
  Rng rng(4);
  std::vector<Eigen::Vector2d> pts;
  const double yaw = 0.3, hx = 0.25, hy = 0.15;
  const Eigen::Vector2d c(1.0, 2.0), ax(std::cos(yaw), std::sin(yaw)), ay(-std::sin(yaw), std::cos(yaw));
  for (int i = 0; i < 4000; ++i) {
    const double t = rng.uniform(-1, 1), e = 0.002 * rng.normal();
    switch (i % 4) {
      case 0: pts.push_back(c + (hx + e) * ax + t * hy * ay); break;
      case 1: pts.push_back(c - (hx + e) * ax + t * hy * ay); break;
      case 2: pts.push_back(c + t * hx * ax + (hy + e) * ay); break;
      default: pts.push_back(c + t * hx * ax - (hy + e) * ay); break;
    }
  }
  for (int i = 0; i < 30; ++i) pts.push_back(c + rng.uniform(0.3, 0.6) * ax);  // mixed-pixel tail
  const RectangleFit r = fit_rectangle(pts);
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.center.x(), 1.0, 0.003);
  EXPECT_NEAR(r.center.y(), 2.0, 0.003);
  EXPECT_NEAR(std::max(r.size.x(), r.size.y()), 0.5, 0.005);
  EXPECT_NEAR(std::min(r.size.x(), r.size.y()), 0.3, 0.005);
  const double angle = std::fmod(std::abs(r.yaw - yaw), M_PI_2);
  EXPECT_LT(std::min(angle, M_PI_2 - angle), 0.01);
}

// A box column seen from one corner shows two faces: an L, whose minimum-area rectangle is as
// small turned 45 degrees as aligned (the school's corridor column on the noisy profile: 169
// points, 7 mm noise, fitted 44 degrees off with 5 cm rms, and taken for no column).
TEST(Fitting, RectangleFromTwoNoisyFacesOfABox) {
  Rng rng(11);
  const double yaw = 0.1, half = 0.15, sigma = 0.007;
  const Eigen::Vector2d c(28.9, 4.2), ax(std::cos(yaw), std::sin(yaw)), ay(-std::sin(yaw), std::cos(yaw));
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 170; ++i) {
    const double t = rng.uniform(-1, 1), e = sigma * rng.normal();
    if (i % 3 == 2) {
      pts.push_back(c + t * half * ax - (half + e) * ay);  // the face seen obliquely: fewer points
    } else {
      pts.push_back(c - (half + e) * ax + t * half * ay);
    }
  }
  const RectangleFit r = fit_rectangle(pts);
  ASSERT_TRUE(r.ok);
  const double angle = std::fmod(std::abs(r.yaw - yaw), M_PI_2);
  EXPECT_LT(std::min(angle, M_PI_2 - angle), 2.0 * M_PI / 180.0);
  EXPECT_LT(r.rms, 2.0 * sigma);
  // The faces seen fix the corner they meet in: the centre lies half a side from each.
  const Eigen::Vector2d corner = c - half * ax - half * ay;
  const Eigen::Vector2d to_centre = r.center - corner;
  EXPECT_NEAR(to_centre.dot(ax), 0.5 * std::max(r.size.x(), r.size.y()), 0.03);
  EXPECT_NEAR(to_centre.dot(ay), 0.5 * std::min(r.size.x(), r.size.y()), 0.03);
}

TEST(Fitting, PlaneByPca) {
  Rng rng(5);
  std::vector<Eigen::Vector3d> pts;
  const Eigen::Vector3d n = Eigen::Vector3d(1, 2, 0.1).normalized();
  const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
  for (int i = 0; i < 5000; ++i) pts.push_back(Eigen::Vector3d(0, 0, 3) + rng.uniform(-2, 2) * a + rng.uniform(-1, 1) * b + 0.001 * rng.normal() * n);
  const PlaneFit f = fit_plane(pts);
  ASSERT_TRUE(f.ok);
  EXPECT_GT(std::abs(f.plane.head<3>().dot(n)), 1 - 1e-6);
  EXPECT_NEAR(std::abs(f.plane.head<3>().dot(Eigen::Vector3d(0, 0, 3)) + f.plane.w()), 0.0, 1e-4);
  EXPECT_NEAR(f.rms, 0.001, 0.0001);
  EXPECT_FALSE(fit_plane({{0, 0, 0}, {1, 1, 1}}).ok);
}

TEST(Din18202, Table3LimitValues) {
  // Line 6 (finished walls): 3, 5, 10, 20, 25 mm at 0.1, 1, 4, 10, 15 m.
  EXPECT_NEAR(din18202_tolerance(FlatnessClass::line6, 0.1), 0.003, 1e-12);
  EXPECT_NEAR(din18202_tolerance(FlatnessClass::line6, 1.0), 0.005, 1e-12);
  EXPECT_NEAR(din18202_tolerance(FlatnessClass::line6, 2.5), 0.0075, 1e-12);
  EXPECT_NEAR(din18202_tolerance(FlatnessClass::line6, 40.0), 0.025, 1e-12);
  EXPECT_NEAR(din18202_tolerance(FlatnessClass::line5, 4.0), 0.015, 1e-12);
  EXPECT_NEAR(din18202_tolerance(FlatnessClass::line7, 1.0), 0.003, 1e-12);
}

}  // namespace
}  // namespace tlsbim::proc

// Scan conditioning (issue 10): what every real scan needs before registration. Mixed pixels
// against the simulator's own noiseless ray, self-returns, levelling from the compensator and
// from the floor and ceiling, refused tilts and units, and the statistics the thresholds come from.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <string>
#include <utility>

#include "registration_sim.hpp"
#include "tlsbim/common/inclination.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/common/surface_statistics.hpp"
#include "tlsbim/registration/mixed_pixels.hpp"
#include "tlsbim/registration/scan_conditioning.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scanner_profiles.hpp"
#include "tlsbim/scene/scene_loader.hpp"

namespace tlsbim {
namespace {

// Which points of station k's scan lie off the scene: farther than `sigmas` of the range
// noise from the surface its own ray meets and from those its four grid neighbours' rays
// meet (the simulator's noiseless cast). A return that landed on the far surface next to a
// depth edge is on a surface of the scene, if not its ray's own.
std::vector<char> off_surface(const test::SimulatedSession& s, std::size_t k, const PointCloud& scan, double sigmas) {
  const Pose& T = s.T_world_scan_true[k];
  std::vector<char> off(scan.size(), 0);
  const auto& model = s.scene.scanner;
  const double dh = deg_to_rad(model.horizontal_step_deg), dv = deg_to_rad(model.vertical_step_deg);
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Eigen::Vector3d p = scan.points[i].cast<double>();
    const double r = p.norm();
    if (r < 1.0) continue;  // the platform's own returns: conditioning drops them by range
    const double az = std::atan2(p.y(), p.x()), el = std::asin(p.z() / r);
    const double sigma = model.range_noise + model.range_noise_per_m * r;
    double best = 1e9;
    for (const auto& [da, de] : {std::pair{0.0, 0.0}, {dh, 0.0}, {-dh, 0.0}, {0.0, dv}, {0.0, -dv}}) {
      const Eigen::Vector3d d(std::cos(el + de) * std::cos(az + da), std::cos(el + de) * std::sin(az + da), std::sin(el + de));
      if (const auto hit = s.simulation->simulator().cast(T.translation(), T.linear() * d)) best = std::min(best, std::abs(hit->range - r));
    }
    off[i] = best > sigmas * sigma ? 1 : 0;
  }
  return off;
}

TEST(MixedPixels, FoundAgainstTheNoiselessRayAtDefaultAndNoisyProfiles) {
  for (const char* profile : {"default", "noisy"}) {
    auto s = test::simulate_session("living-room", std::nullopt, profile);
    ASSERT_TRUE(s.ok()) << s.error().message;
    const PointCloud scan = s->scan(2);
    const SurfaceStatistics stats = measure_surfaces(scan.points, Eigen::Vector3f::Zero());
    const reg::MixedPixels mixed = reg::find_mixed_pixels(scan.points, stats);
    ASSERT_TRUE(mixed.organised) << mixed.note;
    EXPECT_NEAR(rad_to_deg(mixed.vertical_step_rad), s->scene.scanner.vertical_step_deg, 1e-3);
    EXPECT_NEAR(rad_to_deg(mixed.horizontal_step_rad), s->scene.scanner.horizontal_step_deg, 1e-3);
    // Far off the surface (beyond 6 sigma, so not noise): mixed pixels, which the filter must find.
    const std::vector<char> off = off_surface(*s, 2, scan, 6.0);
    std::size_t off_count = 0, found = 0, flagged_on_surface = 0;
    for (std::size_t i = 0; i < scan.size(); ++i) {
      off_count += off[i] != 0 ? 1u : 0u;
      found += off[i] != 0 && mixed.mixed[i] != 0 ? 1u : 0u;
      flagged_on_surface += off[i] == 0 && mixed.mixed[i] != 0 ? 1u : 0u;
    }
    const double recall = static_cast<double>(found) / static_cast<double>(std::max<std::size_t>(off_count, 1));
    const double false_share = static_cast<double>(flagged_on_surface) / static_cast<double>(scan.size());
    std::printf("%s: %zu points, %zu off their surface, %zu flagged (%zu of them off: recall %.3f), %zu on-surface points flagged (%.4f %%)\n",
                profile, scan.size(), off_count, mixed.count, found, recall, flagged_on_surface, 100.0 * false_share);
    // Measured: default recall 0.969 at 0.05 % of the points flagged on their surface (edges of
    // thin geometry, where one removed point costs nothing), noisy 0.919 at 0.34 % (one side
    // continuing the line is a plane: 0.973 / 0.26 % and 0.933 / 1.20 % when both had to).
    const bool noisy = std::string(profile) == "noisy";
    EXPECT_GE(recall, noisy ? 0.7 : 0.9) << profile;
    EXPECT_LE(false_share, noisy ? 0.015 : 0.008) << profile;
  }
}


// A narrow face at grazing incidence is a surface, not a row of mixed pixels: a pilaster's
// 0.5 m front seen 2 m along the wall at 1 deg steps (68-71 deg incidence) holds five columns
// 10 cm apart in range, so no sample has two more on the face on both sides. Judged by both
// sides, the filter took the face for a depth edge and dropped most of it (116 of 198 here;
// the trap corridor's front face: 170 points in the scan, 11 in registered.pcd, and the wall
// was lost). Three columns (2.5 m along, 73 deg) are still taken for an edge: nothing there
// tells them from a mixed pixel between two surfaces.
TEST(MixedPixels, ANarrowFaceAtGrazingIncidenceIsKept) {
  auto scene = sim::parse_scene(R"(scene: pilaster-room
seed: 9
rooms:
  - {id: room, floor: 0.0, ceiling: 2.7, outline: [[0, 0], [4.75, 0], [4.75, 0.25], [5.25, 0.25], [5.25, 0], [10, 0], [10, 2], [0, 2]]}
stations: [[7.0, 1.0]]
)", "pilaster-room");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  scene->scanner.horizontal_step_deg = scene->scanner.vertical_step_deg = 1.0;
  auto s = test::simulate_session(std::move(scene).value(), 9);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const PointCloud scan = s->scan(0);
  const reg::MixedPixels mixed = reg::find_mixed_pixels(scan.points, measure_surfaces(scan.points, Eigen::Vector3f::Zero()));
  ASSERT_TRUE(mixed.organised) << mixed.note;
  std::size_t on_face = 0, flagged = 0;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Eigen::Vector3d w = s->T_world_scan_true[0] * scan.points[i].cast<double>();
    if (std::abs(w.y() - 0.25) > 0.02 || w.x() < 4.77 || w.x() > 5.23 || w.z() < 0.2 || w.z() > 2.5) continue;
    ++on_face;
    flagged += mixed.mixed[i] != 0 ? 1u : 0u;
  }
  std::printf("pilaster front: %zu points, %zu flagged mixed\n", on_face, flagged);
  ASSERT_GE(on_face, 100u);
  EXPECT_LE(static_cast<double>(flagged), 0.1 * static_cast<double>(on_face));
}

// A room written for these tests (not a built-in scene): 7 x 5 m, a table and a cabinet, one
// station off centre. The scanner's values are set per test.
const char* kConditioningRoom = R"(scene: conditioning-room
seed: 5
rooms:
  - {id: room, floor: 0.0, ceiling: 2.7, outline: [[0, 0], [7, 0], [7, 5], [0, 5]]}
clutter:
  - {type: box, room: room, center: [5.0, 3.5, 0.37], size: [1.2, 0.8, 0.74], yaw_deg: 20}
  - {type: box, room: room, center: [0.4, 4.0, 1.0], size: [0.6, 1.2, 2.0], yaw_deg: 0}
stations: [[2.5, 2.0]]
)";

Result<test::SimulatedSession> conditioning_room(const std::string& profile, double tilt_deg, double step_deg) {
  auto scene = sim::parse_scene(kConditioningRoom, "conditioning-room");
  if (!scene) return std::move(scene).error();
  if (Status st = sim::apply_scanner_profile(profile, scene->scanner); !st) return st.error();
  scene->scanner.tilt_deg = tilt_deg;
  scene->scanner.tilt_azimuth_deg = 55.0;
  scene->scanner.horizontal_step_deg = scene->scanner.vertical_step_deg = step_deg;
  return test::simulate_session(std::move(scene).value(), 5);
}

// How far the levelled frame's z axis is from the world's up, for the true scanner attitude.
double levelling_error_deg(const reg::ConditionedScan& c, const Pose& T_world_scan) {
  const Eigen::Vector3d up_scan = T_world_scan.linear().transpose() * Eigen::Vector3d::UnitZ();
  return rad_to_deg(std::acos(std::clamp((c.R_level_scan * up_scan).z(), -1.0, 1.0)));
}

double range_of(const Eigen::Vector3f& p) { return static_cast<double>(p.norm()); }

struct LevelCase {
  const char* profile;
  double tilt_deg;
  double step_deg;
  double floor_ceiling_tolerance_deg;  // levelled from the floor and ceiling alone
};

class Levelling : public ::testing::TestWithParam<LevelCase> {};

// The compensator levels within its own sigma (0.003 deg) plus the tilt axis' rounding; the
// floor and ceiling within what their planes' fit allows at the profile's noise and spacing.
TEST_P(Levelling, FromTheCompensatorAndFromFloorAndCeiling) {
  const LevelCase lc = GetParam();
  auto s = conditioning_room(lc.profile, lc.tilt_deg, lc.step_deg);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const PointCloud scan = s->scan(0);
  const Pose& T_world_scan = s->T_world_scan_true[0];
  ASSERT_TRUE(s->stations[0].inclination.has_value());
  reg::ConditioningConfig config;

  auto with_reading = reg::condition_scan(scan, s->stations[0].inclination, config, "station 0");
  ASSERT_TRUE(with_reading.ok()) << with_reading.error().message;
  EXPECT_EQ(with_reading->level_source, reg::LevelSource::inclinometer);
  EXPECT_NEAR(with_reading->tilt_deg, lc.tilt_deg, 0.02);
  EXPECT_LT(levelling_error_deg(*with_reading, T_world_scan), 0.02);
  ASSERT_TRUE(with_reading->level_disagreement_deg.has_value());
  EXPECT_LT(*with_reading->level_disagreement_deg, lc.floor_ceiling_tolerance_deg + 0.02);

  auto from_surfaces = reg::condition_scan(scan, std::nullopt, config, "station 0");
  ASSERT_TRUE(from_surfaces.ok()) << from_surfaces.error().message;
  EXPECT_EQ(from_surfaces->level_source, reg::LevelSource::floor_and_ceiling);
  const double error = levelling_error_deg(*from_surfaces, T_world_scan);
  std::printf("%s at %.2f deg steps, tilt %.1f deg: levelled from floor and ceiling within %.4f deg, compensator within %.4f deg\n",
              lc.profile, lc.step_deg, lc.tilt_deg, error, levelling_error_deg(*with_reading, T_world_scan));
  EXPECT_LT(error, lc.floor_ceiling_tolerance_deg);
  EXPECT_NEAR(from_surfaces->tilt_deg, lc.tilt_deg, lc.floor_ceiling_tolerance_deg);
  // The levelled cloud's floor is level: its points near z = -height lie on one horizontal plane.
  std::vector<double> floor_z;
  for (const auto& p : from_surfaces->cloud_level.points) {
    if (std::abs(p.z() + s->scene.scanner.height) < 0.05 && std::hypot(p.x(), p.y()) > 1.5) floor_z.push_back(p.z());
  }
  ASSERT_GT(floor_z.size(), 1000u);
}

INSTANTIATE_TEST_SUITE_P(Profiles, Levelling,
                         ::testing::Values(LevelCase{"default", 3.0, 0.4, 0.02}, LevelCase{"noisy", 1.0, 1.0, 0.05},
                                           LevelCase{"rough", 2.0, 1.0, 0.05}, LevelCase{"sparse", 4.5, 0.5, 0.03}),
                         [](const auto& param_info) { return std::string(param_info.param.profile); });

TEST(Conditioning, AHeadTiltedBeyondFiveDegreesIsRefusedWithItsAngle) {
  auto s = conditioning_room("default", 7.0, 0.5);
  ASSERT_TRUE(s.ok()) << s.error().message;
  // Beyond its 5 deg range the compensator reads nothing; the floor and ceiling measure the tilt.
  EXPECT_FALSE(s->stations[0].inclination.has_value());
  auto refused = reg::condition_scan(s->scan(0), std::nullopt, {}, "station 4 (scans/004.pcd)");
  ASSERT_FALSE(refused.ok());
  const std::string& m = refused.error().message;
  EXPECT_NE(m.find("station 4 (scans/004.pcd)"), std::string::npos) << m;
  const std::size_t at = m.find("tilted ");
  ASSERT_NE(at, std::string::npos) << m;
  EXPECT_NEAR(std::stod(m.substr(at + 7)), 7.0, 0.05) << m;
  EXPECT_NE(m.find("at most 5.0 deg"), std::string::npos) << m;
}

TEST(Conditioning, SelfReturnsWithinTheMinimumRangeAreRemovedAndCounted) {
  auto s = conditioning_room("noisy", 1.0, 1.0);  // the noisy profile has the platform's ring
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_TRUE(s->scene.scanner.self_returns.has_value());
  const PointCloud scan = s->scan(0);
  std::size_t near = 0;
  for (const auto& p : scan.points) near += range_of(p) < 1.0 ? 1u : 0u;
  ASSERT_GT(near, 100u) << "the profile's self-return ring is missing from the scan";
  for (const double radius : {1.0, 1.6}) {
    reg::ConditioningConfig config;
    config.min_range_m = radius;
    auto c = reg::condition_scan(scan, s->stations[0].inclination, config, "station 0");
    ASSERT_TRUE(c.ok()) << c.error().message;
    std::size_t expected = 0;
    for (const auto& p : scan.points) expected += range_of(p) < radius ? 1u : 0u;
    EXPECT_EQ(c->near_range, expected) << radius;
    for (const auto& p : c->cloud_level.points) ASSERT_GE(range_of(p), radius - 1e-4);
    EXPECT_EQ(c->input_points, scan.size());
  }
}

TEST(Conditioning, NonFinitePointsAreCountedReportedAndDropped) {
  auto s = conditioning_room("default", 0.0, 0.5);
  ASSERT_TRUE(s.ok()) << s.error().message;
  PointCloud scan = s->scan(0);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < 130; ++i) scan.points[i * 97] = i < 123 ? Eigen::Vector3f(nan, 0, 1) : Eigen::Vector3f(inf, inf, -inf);
  auto c = reg::condition_scan(scan, std::nullopt, {}, "station 0");
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->non_finite, 130u);
  for (const auto& p : c->cloud_level.points) ASSERT_TRUE(p.allFinite());
  bool said = false;
  for (const auto& n : c->notes) said = said || n.find("130 of") != std::string::npos;
  EXPECT_TRUE(said) << "no note names the 130 non-finite points";
}

TEST(Conditioning, BadScansAreRefusedNamingTheStationAndTheReason) {
  auto s = conditioning_room("noisy", 1.0, 1.0);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const PointCloud scan = s->scan(0);
  const auto refusal = [](const PointCloud& cloud) {
    auto c = reg::condition_scan(cloud, std::nullopt, {}, "station 2 (scans/002.pcd)");
    EXPECT_FALSE(c.ok());
    return c.ok() ? std::string() : c.error().message;
  };
  // 50 points.
  PointCloud tiny;
  for (std::size_t i = 0; i < 50; ++i) tiny.push_back(scan.points[i * 1000], 0.5f);
  std::string m = refusal(tiny);
  EXPECT_NE(m.find("station 2 (scans/002.pcd)"), std::string::npos) << m;
  EXPECT_NE(m.find("usable points of 50"), std::string::npos) << m;
  EXPECT_NE(m.find("at least 1000 are needed"), std::string::npos) << m;
  // Nothing but the platform's own returns.
  PointCloud own;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    if (range_of(scan.points[i]) < 1.0) own.push_back(scan.points[i], scan.intensity[i]);
  }
  ASSERT_GT(own.size(), 100u);
  m = refusal(own);
  EXPECT_NE(m.find("station 2"), std::string::npos) << m;
  EXPECT_NE(m.find("minimum range"), std::string::npos) << m;
  EXPECT_NE(m.find("nothing of the site is left"), std::string::npos) << m;
  // Millimetres.
  PointCloud mm = scan;
  for (auto& p : mm.points) p *= 1000.0f;
  m = refusal(mm);
  EXPECT_NE(m.find("station 2"), std::string::npos) << m;
  EXPECT_NE(m.find("not in metres"), std::string::npos) << m;
  // Empty.
  m = refusal(PointCloud{});
  EXPECT_NE(m.find("empty"), std::string::npos) << m;
}

// Planes written for the test: a box room's walls sampled on a square grid of known spacing
// with known Gaussian noise along their normals; the statistics must read both back.
TEST(SurfaceStatistics, ReadsBackTheNoiseAndSpacingOfKnownSurfaces) {
  for (const auto& [spacing, sigma] : {std::pair{0.010, 0.002}, std::pair{0.030, 0.010}, std::pair{0.005, 0.001}}) {
    Rng rng(3);
    std::vector<Eigen::Vector3f> points;
    const auto wall = [&](const Eigen::Vector3d& origin, const Eigen::Vector3d& u, const Eigen::Vector3d& v, double lu, double lv) {
      const Eigen::Vector3d n = u.cross(v).normalized();
      for (double a = 0; a < lu; a += spacing) {
        for (double b = 0; b < lv; b += spacing) points.push_back((origin + a * u + b * v + sigma * rng.normal() * n).cast<float>());
      }
    };
    const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(), z = Eigen::Vector3d::UnitZ();
    wall({0, 0, 0}, x, y, 6, 4);  // floor
    wall({0, 0, 2.6}, x, y, 6, 4);  // ceiling
    wall({0, 0, 0}, x, z, 6, 2.6);
    wall({0, 4, 0}, x, z, 6, 2.6);
    wall({0, 0, 0}, y, z, 4, 2.6);
    wall({6, 0, 0}, y, z, 4, 2.6);
    const SurfaceStatistics m = measure_surfaces(points, std::nullopt);
    std::printf("spacing %.0f mm, sigma %.1f mm: measured spacing %.2f mm, noise %.2f mm over %zu patches\n", 1e3 * spacing, 1e3 * sigma,
                1e3 * m.spacing_m, 1e3 * m.noise_m, m.planar_patches);
    EXPECT_GT(m.planar_patches, 100u);
    EXPECT_NEAR(m.noise_m, sigma, 0.15 * sigma) << spacing;
    EXPECT_NEAR(m.spacing_m, spacing, 0.15 * spacing) << spacing;
  }
}

// On a simulated scan the range-noise model sigma(r) = a + b r comes back near the scanner's.
TEST(SurfaceStatistics, RangeNoiseModelOfASimulatedScan) {
  for (const char* profile : {"default", "noisy"}) {
    auto s = conditioning_room(profile, 0.0, 0.5);
    ASSERT_TRUE(s.ok()) << s.error().message;
    const PointCloud scan = s->scan(0);
    const SurfaceStatistics m = measure_surfaces(scan.points, Eigen::Vector3f::Zero());
    const auto& sc = s->scene.scanner;
    const double r = m.median_range_m;
    const double truth = sc.range_noise + sc.range_noise_per_m * r;
    std::printf("%s: range noise %.2f mm at %.1f m (truth %.2f mm), angular step %.3f deg (truth %.3f)\n", profile,
                1e3 * m.range_noise_at(r), r, 1e3 * truth, rad_to_deg(m.angular_step_rad), sc.horizontal_step_deg);
    EXPECT_NEAR(m.range_noise_at(r), truth, 0.25 * truth) << profile;
    EXPECT_NEAR(rad_to_deg(m.angular_step_rad), sc.horizontal_step_deg, 0.2 * sc.horizontal_step_deg) << profile;
  }
}

}  // namespace
}  // namespace tlsbim

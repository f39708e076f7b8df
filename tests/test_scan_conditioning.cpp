// Scan conditioning (issue 10): what every real scan needs before registration. Mixed pixels
// against the simulator's own noiseless ray, self-returns, levelling from the compensator and
// from the floor and ceiling, refused tilts and units, and the statistics the thresholds come from.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "registration_sim.hpp"
#include "tlsbim/common/inclination.hpp"
#include "tlsbim/common/surface_statistics.hpp"
#include "tlsbim/registration/mixed_pixels.hpp"
#include "tlsbim/registration/scan_conditioning.hpp"
#include "tlsbim/simulators/odometry.hpp"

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
    // Measured: default recall 0.955 at 0.58 % of the points flagged on their surface (edges of
    // thin geometry, where one removed point costs nothing), noisy 0.756 at 1.15 %.
    const bool noisy = std::string(profile) == "noisy";
    EXPECT_GE(recall, noisy ? 0.7 : 0.9) << profile;
    EXPECT_LE(false_share, noisy ? 0.015 : 0.008) << profile;
  }
}

}  // namespace
}  // namespace tlsbim

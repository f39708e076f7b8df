// Registration accuracy on the built-in scenes at the scanner's default density: every
// station registered, rotation error <= 0.05 deg and translation error <= 3 mm at every
// station (issue 4). First with the simulator's odometry (default drift: 2 % of distance,
// 1 deg per metre), then with the odometry of a robot driven leg by leg, whose heading error
// bends every leg (tests/registration_sim.hpp: driven_priors), as `tlsbim scan` gets it from
// the robot driver; the school floor with three times the heading drift measured there, so
// that stations whose standard search fails must be found by the wide search, and a failed
// leg must not take the rest of the path with it.
// One test per scene, so that ctest's one-process-per-test runs each simulation once.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <utility>
#include <vector>

#include "registration_sim.hpp"
#include "tlsbim/evaluation/registration_metrics.hpp"

namespace tlsbim {
namespace {

// The largest error of a consecutive pair's relative prior against the truth.
std::pair<double, double> relative_prior_error_max(const test::SimulatedSession& session, const std::vector<reg::StationInput>& stations) {
  double trans = 0.0, rot = 0.0;
  for (std::size_t k = 1; k < stations.size(); ++k) {
    const Pose truth = session.T_world_scan_true[k - 1].inverse() * session.T_world_scan_true[k];
    const Pose prior = stations[k - 1].T_world_scan_prior.inverse() * stations[k].T_world_scan_prior;
    trans = std::max(trans, (truth.translation() - prior.translation()).norm());
    rot = std::max(rot, rad_to_deg(rotation_angle_between(truth, prior)));
  }
  return {trans, rot};
}

void expect_accurate_registration(const test::SimulatedSession& session, const std::vector<reg::StationInput>& stations,
                                  const reg::ScanLoader& load, const std::string& label) {
  auto registration = reg::register_stations(stations, load, reg::RegistrationConfig{});
  ASSERT_TRUE(registration.ok()) << registration.error().message;
  std::vector<std::optional<Pose>> estimated;
  double prior_error_max = 0.0;
  for (std::size_t k = 0; k < registration->stations.size(); ++k) {
    const reg::StationResult& s = registration->stations[k];
    EXPECT_TRUE(s.registered) << label << ": " << s.name << ": " << s.reason;
    estimated.push_back(s.registered ? std::optional<Pose>(s.T_world_scan) : std::nullopt);
    prior_error_max = std::max(prior_error_max, (s.T_world_scan_prior.translation() - session.T_world_scan_true[k].translation()).norm());
  }
  auto metrics = eval::evaluate_registration(estimated, session.T_world_scan_true, registration->anchor);
  ASSERT_TRUE(metrics.ok()) << metrics.error().message;
  ::testing::Test::RecordProperty(label + "_rot_err_deg_max", std::to_string(metrics->rot_err_deg_max));
  ::testing::Test::RecordProperty(label + "_trans_err_mm_max", std::to_string(metrics->trans_err_mm_max));
  const auto [rel_trans, rel_rot] = relative_prior_error_max(session, stations);
  std::printf("%s: %d/%d registered, %zu edges, prior error up to %.0f mm (consecutive pairs up to %.0f mm, %.1f deg); rotation error max "
              "%.4f deg (mean %.4f), translation error max %.2f mm (mean %.2f), %.1f s\n",
              label.c_str(), metrics->registered, metrics->stations, registration->edges.size(), prior_error_max * 1e3, rel_trans * 1e3, rel_rot,
              metrics->rot_err_deg_max, metrics->rot_err_deg_mean, metrics->trans_err_mm_max, metrics->trans_err_mm_mean, registration->seconds);
  EXPECT_EQ(metrics->registered, metrics->stations) << label;
  EXPECT_LE(metrics->rot_err_deg_max, 0.05) << label;
  EXPECT_LE(metrics->trans_err_mm_max, 3.0) << label;
  for (const reg::EdgeResult& e : registration->edges) {
    EXPECT_TRUE(e.edge.icp.converged) << label << ": " << e.from << "-" << e.to;
    EXPECT_EQ(e.edge.icp.information.rows(), 6);
  }
}

Result<test::SimulatedSession> default_session(const std::string& scene_name) {
  auto session = test::simulate_session(scene_name);
  if (!session) return session;
  const auto& drift = session->scene.robot.odometry_drift;
  EXPECT_GE(drift.distance_pct, 2.0);  // the default drift, not a gentler one
  EXPECT_GE(drift.yaw_deg_per_m, 1.0);
  EXPECT_DOUBLE_EQ(session->scene.scanner.horizontal_step_deg, 0.2);  // default density
  return session;
}

void expect_accurate_registration(const std::string& scene_name) {
  auto session = default_session(scene_name);
  ASSERT_TRUE(session.ok()) << session.error().message;
  expect_accurate_registration(*session, session->stations, session->loader(), scene_name);
}

TEST(RegistrationAccuracy, LivingRoomAtDefaultDensityAndDrift) { expect_accurate_registration("living-room"); }

// 30 stations over 115 m of path: priors off by up to a metre and 13 deg, corridor pairs
// degenerate along the corridor, classrooms linked only through their doors.
TEST(RegistrationAccuracy, SchoolFloorAtDefaultDensityAndDrift) { expect_accurate_registration("school-floor"); }

// Driven odometry, several draws: at the drift measured through the devices (1 deg/m, 2 %)
// and at three times the heading drift. The scans are ray-cast once and kept.
TEST(RegistrationAccuracy, LivingRoomWithDrivenOdometryPriors) {
  auto session = default_session("living-room");
  ASSERT_TRUE(session.ok()) << session.error().message;
  const reg::ScanLoader load = reg::make_caching_loader(session->loader(), std::size_t{1} << 30);
  const std::vector<std::pair<double, std::uint64_t>> draws = {{1.0, 1}, {1.0, 2}, {3.0, 3}};  // deg/m, seed
  for (const auto& [yaw_deg_per_m, seed] : draws) {
    const auto stations = test::driven_priors(*session, {2.0, yaw_deg_per_m, seed});
    char label[96];
    std::snprintf(label, sizeof label, "living-room_driven_%.0fdeg_per_m_seed%u", yaw_deg_per_m, static_cast<unsigned>(seed));
    expect_accurate_registration(*session, stations, load, label);
  }
}

// Three times the measured heading drift: consecutive priors off by up to 1.6 m and 27 deg
// (seed 1). Stations 2, 7, 13 and 19 are beyond the standard search (the gate of one leg)
// and need the wide one; without it every station after 7 was predicted across the failed
// leg and 24 of 30 stayed unregistered.
TEST(RegistrationAccuracy, SchoolFloorWithDrivenOdometryPriorsAtThreeTimesTheDrift) {
  auto session = default_session("school-floor");
  ASSERT_TRUE(session.ok()) << session.error().message;
  const auto stations = test::driven_priors(*session, {2.0, 3.0, 1});
  const auto [rel_trans, rel_rot] = relative_prior_error_max(*session, stations);
  EXPECT_GT(rel_trans, 1.0);  // the draw is as hard as said
  EXPECT_GT(rel_rot, 20.0);
  expect_accurate_registration(*session, stations, session->loader(), "school-floor_driven_3deg_per_m");
}

}  // namespace
}  // namespace tlsbim

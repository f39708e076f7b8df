// Registration accuracy on the built-in scenes at the scanner's default density and the
// default odometry drift (2 % of distance, 1 deg per metre): every station registered,
// rotation error <= 0.05 deg and translation error <= 3 mm at every station (issue 4).
// One test per scene, so that ctest's one-process-per-test runs each simulation once.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "registration_sim.hpp"
#include "tlsbim/evaluation/registration_metrics.hpp"

namespace tlsbim {
namespace {

void expect_accurate_registration(const std::string& scene_name) {
  auto session = test::simulate_session(scene_name);
  ASSERT_TRUE(session.ok()) << session.error().message;
  const auto& drift = session->scene.robot.odometry_drift;
  ASSERT_GE(drift.distance_pct, 2.0);  // the default drift, not a gentler one
  ASSERT_GE(drift.yaw_deg_per_m, 1.0);
  ASSERT_DOUBLE_EQ(session->scene.scanner.horizontal_step_deg, 0.2);  // default density

  auto registration = reg::register_stations(session->stations, session->loader(), reg::RegistrationConfig{});
  ASSERT_TRUE(registration.ok()) << registration.error().message;
  std::vector<std::optional<Pose>> estimated;
  double prior_error_max = 0.0;
  for (std::size_t k = 0; k < registration->stations.size(); ++k) {
    const reg::StationResult& s = registration->stations[k];
    EXPECT_TRUE(s.registered) << s.name << ": " << s.reason;
    estimated.push_back(s.registered ? std::optional<Pose>(s.T_world_scan) : std::nullopt);
    prior_error_max = std::max(prior_error_max, (s.T_world_scan_prior.translation() - session->T_world_scan_true[k].translation()).norm());
  }
  auto metrics = eval::evaluate_registration(estimated, session->T_world_scan_true, registration->anchor);
  ASSERT_TRUE(metrics.ok()) << metrics.error().message;
  ::testing::Test::RecordProperty("rot_err_deg_max", std::to_string(metrics->rot_err_deg_max));
  ::testing::Test::RecordProperty("trans_err_mm_max", std::to_string(metrics->trans_err_mm_max));
  std::printf("%s: %d/%d registered, %zu edges, prior error up to %.0f mm; rotation error max %.4f deg (mean %.4f), "
              "translation error max %.2f mm (mean %.2f), %.1f s\n",
              scene_name.c_str(), metrics->registered, metrics->stations, registration->edges.size(), prior_error_max * 1e3,
              metrics->rot_err_deg_max, metrics->rot_err_deg_mean, metrics->trans_err_mm_max, metrics->trans_err_mm_mean,
              registration->seconds);
  EXPECT_EQ(metrics->registered, metrics->stations);
  EXPECT_LE(metrics->rot_err_deg_max, 0.05);
  EXPECT_LE(metrics->trans_err_mm_max, 3.0);
  for (const reg::EdgeResult& e : registration->edges) {
    EXPECT_TRUE(e.edge.icp.converged) << e.from << "-" << e.to;
    EXPECT_EQ(e.edge.icp.information.rows(), 6);
  }
}

TEST(RegistrationAccuracy, LivingRoomAtDefaultDensityAndDrift) { expect_accurate_registration("living-room"); }

// 30 stations over 115 m of path: priors off by up to a metre and 13 deg, corridor pairs
// degenerate along the corridor, classrooms linked only through their doors.
TEST(RegistrationAccuracy, SchoolFloorAtDefaultDensityAndDrift) { expect_accurate_registration("school-floor"); }

}  // namespace
}  // namespace tlsbim

// Registration building blocks and their contracts: voxel grid, kd-tree, pairwise ICP
// against known transforms (parameterised over the ways it is run, each with explicit
// tolerances, as small_gicp's tests do), bad input, scans that overlap nothing, the pose
// graph dropping a corrupted edge, the metrics, and `tlsbim register` on a session directory.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <ostream>
#include <random>

#include "cli_run.hpp"
#include "registration_sim.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/pose_json.hpp"
#include "tlsbim/evaluation/registration_metrics.hpp"
#include "tlsbim/registration/icp.hpp"
#include "tlsbim/registration/kdtree.hpp"
#include "tlsbim/registration/overlap_graph.hpp"
#include "tlsbim/registration/pose_graph.hpp"
#include "tlsbim/registration/poses_file.hpp"
#include "tlsbim/registration/voxel_grid.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;

double rotation_error_deg(const Pose& a, const Pose& b) { return rad_to_deg(rotation_angle_between(a, b)); }
double translation_error_mm(const Pose& a, const Pose& b) { return (a.translation() - b.translation()).norm() * 1e3; }

Pose perturbed(const Pose& T, const Eigen::Vector3d& dt, double yaw_deg, double tilt_deg = 0.0) {
  Pose out = T;
  out.linear() = (Eigen::AngleAxisd(deg_to_rad(yaw_deg), Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(deg_to_rad(tilt_deg), Eigen::Vector3d::UnitX()))
                     .toRotationMatrix() *
                 T.linear();
  out.translation() += dt;
  return out;
}

// ---------------------------------------------------------------- voxel grid, kd-tree

TEST(VoxelGrid, CentroidsAndMeanIntensityPerVoxel) {
  PointCloud c;
  c.push_back({0.01f, 0.01f, 0.01f}, 0.2f);
  c.push_back({0.03f, 0.05f, 0.07f}, 0.4f);  // same 0.1 m voxel
  c.push_back({0.15f, 0.01f, 0.01f}, 1.0f);  // the next one along x
  c.push_back({std::nanf(""), 0.0f, 0.0f}, 0.5f);
  auto v = reg::voxel_downsample(c, 0.1);
  ASSERT_TRUE(v.ok()) << v.error().message;
  ASSERT_EQ(v->size(), 2u);
  EXPECT_NEAR(v->points[0].x(), 0.02f, 1e-6f);
  EXPECT_NEAR(v->points[0].z(), 0.04f, 1e-6f);
  EXPECT_NEAR(v->intensity[0], 0.3f, 1e-6f);
  EXPECT_NEAR(v->points[1].x(), 0.15f, 1e-6f);
  EXPECT_FALSE(reg::voxel_downsample(c, 0.0).ok());
  EXPECT_TRUE(reg::voxel_downsample(PointCloud{}, 0.1)->empty());
}

TEST(VoxelGrid, ParallelAndSerialAgree) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-5.0f, 5.0f);
  PointCloud c;
  for (int i = 0; i < 300000; ++i) c.push_back({u(rng), u(rng), u(rng)}, 0.5f);
  auto one = reg::voxel_downsample(c, 0.05, 1), two = reg::voxel_downsample(c, 0.05, 2);
  ASSERT_TRUE(one.ok() && two.ok());
  ASSERT_EQ(one->size(), two->size());
  for (std::size_t i = 0; i < one->size(); ++i) ASSERT_EQ(one->points[i], two->points[i]);
}

TEST(KdTree, NearestAndKnnMatchBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 2.0f);
  std::vector<Eigen::Vector3f> pts(5000);
  for (auto& p : pts) p = {u(rng), u(rng), u(rng)};
  const reg::KdTree tree(pts);
  for (int q = 0; q < 200; ++q) {
    const Eigen::Vector3f x(u(rng), u(rng), u(rng));
    std::size_t best = 0;
    for (std::size_t i = 1; i < pts.size(); ++i) {
      if ((pts[i] - x).squaredNorm() < (pts[best] - x).squaredNorm()) best = i;
    }
    std::uint32_t idx = 0;
    float d2 = 0.0f;
    ASSERT_TRUE(tree.nearest(x, 1.0f, idx, d2));
    EXPECT_EQ(idx, best);
    EXPECT_FALSE(tree.nearest(x, 0.25f * (pts[best] - x).squaredNorm(), idx, d2));  // bound below the nearest
    std::array<std::uint32_t, 8> k{};
    std::array<float, 8> kd{};
    ASSERT_EQ(tree.knn(x, 8, k.data(), kd.data()), 8u);
    EXPECT_EQ(k[0], best);
    EXPECT_TRUE(std::is_sorted(kd.begin(), kd.end()));
  }
  const reg::KdTree empty;
  std::uint32_t idx = 0;
  float d2 = 0.0f;
  EXPECT_FALSE(empty.nearest(Eigen::Vector3f::Zero(), 1.0f, idx, d2));
}

// ---------------------------------------------------------------- pairwise ICP

// Two living-room scans (stations 0 and 1, 2.7 m apart) at 0.4 deg, simulated once.
class PairFixture : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto s = test::simulate_session("living-room", 0.4);
    ASSERT_TRUE(s.ok()) << s.error().message;
    session_ = new test::SimulatedSession(std::move(s.value()));
    target_ = new PointCloud(session_->scan(0));
    source_ = new PointCloud(session_->scan(1));
  }
  static void TearDownTestSuite() {
    delete source_;
    delete target_;
    delete session_;
  }
  static Pose T_true() { return session_->T_world_scan_true[0].inverse() * session_->T_world_scan_true[1]; }
  static test::SimulatedSession* session_;
  static PointCloud* target_;
  static PointCloud* source_;
};
test::SimulatedSession* PairFixture::session_ = nullptr;
PointCloud* PairFixture::target_ = nullptr;
PointCloud* PairFixture::source_ = nullptr;

struct IcpCase {
  std::string name;
  Eigen::Vector3d dt;      // perturbation of the guess
  double yaw_deg = 0.0;
  double tilt_deg = 0.0;
  double yaw_search_deg = 0.0;
  std::size_t first_level = 0;
  bool self = false;       // source = target moved by the true transform (no noise between them)
  double max_rot_deg = 0.0, max_trans_mm = 0.0;
  double translation_search_m = 0.0;
};

void PrintTo(const IcpCase& c, std::ostream* os) { *os << c.name; }

class IcpRecovers : public PairFixture, public ::testing::WithParamInterface<IcpCase> {};

TEST_P(IcpRecovers, KnownTransform) {
  const IcpCase& c = GetParam();
  reg::IcpConfig config;
  config.yaw_search_deg = c.yaw_search_deg;
  config.translation_search_m = c.translation_search_m;
  const Pose T = T_true();
  const PointCloud source = c.self ? transformed(*target_, T.inverse()) : *source_;
  auto t = reg::build_pyramid(*target_, config);
  auto s = reg::build_pyramid(source, config);
  ASSERT_TRUE(t.ok() && s.ok());
  auto r = reg::align(*t, *s, perturbed(T, c.dt, c.yaw_deg, c.tilt_deg), config, c.first_level);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_TRUE(r->converged) << r->message;
  std::printf("%s: rotation error %.5f deg, translation error %.3f mm, %d iterations, %zu inliers, rmse %.2f mm\n", c.name.c_str(),
              rotation_error_deg(r->T_target_source, T), translation_error_mm(r->T_target_source, T), r->iterations, r->inliers,
              r->rmse * 1e3);
  EXPECT_LE(rotation_error_deg(r->T_target_source, T), c.max_rot_deg);
  EXPECT_LE(translation_error_mm(r->T_target_source, T), c.max_trans_mm);
  // The full result: counts, RMSE near the range noise, a symmetric positive information.
  EXPECT_GT(r->iterations, 0);
  EXPECT_GT(r->inliers, 1000u);
  EXPECT_GT(r->overlap, 0.3);
  EXPECT_LT(r->rmse, 0.006);
  EXPECT_TRUE(r->information.isApprox(r->information.transpose()));
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<reg::Matrix6d>(r->information).eigenvalues().minCoeff(), 0.0);
  EXPECT_GT(r->condition, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(
    Methods, IcpRecovers,
    ::testing::Values(IcpCase{"multiscale", {0.10, -0.08, 0.02}, 4.0, 0.5, 0.0, 0, false, 0.02, 1.0},
                      IcpCase{"multiscale_yaw_search", {0.25, 0.20, 0.0}, 22.0, 0.0, 30.0, 0, false, 0.02, 1.0},
                      IcpCase{"fine_levels_only", {0.01, 0.01, -0.005}, 0.3, 0.0, 0.0, 2, false, 0.02, 1.0},
                      IcpCase{"self_same_points", {0.05, -0.05, 0.01}, 3.0, 0.3, 0.0, 0, true, 0.002, 0.2},
                      // A guess off by more than the coarsest level reaches (1.0 m) and the
                      // standard yaw range: the wide search's shifted hypotheses find it.
                      IcpCase{"wide_search", {1.3, -0.9, 0.0}, 40.0, 0.0, 45.0, 0, false, 0.02, 1.0, 2.0}),
    [](const ::testing::TestParamInfo<IcpCase>& param_info) { return param_info.param.name; });

TEST_F(PairFixture, IcpGateRefusesASlideAwayFromThePrior) {
  reg::IcpConfig config;
  config.gate_m = 0.001;  // nothing may move: any real correction is refused, and said why
  auto r = reg::align_clouds(*target_, *source_, perturbed(T_true(), {0.1, 0.0, 0.0}, 2.0), config);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->converged);
  EXPECT_NE(r->message.find("beyond the gate"), std::string::npos) << r->message;
}

TEST(IcpBadInput, EmptyOrMismatchedInputIsAnErrorNotACrash) {
  PointCloud one;
  one.push_back({1.0f, 0.0f, 0.0f}, 0.5f);
  reg::IcpConfig config;
  auto empty_target = reg::align_clouds(PointCloud{}, one, Pose::Identity(), config);
  ASSERT_FALSE(empty_target.ok());
  EXPECT_NE(empty_target.error().message.find("target cloud is empty"), std::string::npos);
  auto empty_source = reg::align_clouds(one, PointCloud{}, Pose::Identity(), config);
  ASSERT_FALSE(empty_source.ok());
  EXPECT_NE(empty_source.error().message.find("source cloud is empty"), std::string::npos);
  EXPECT_FALSE(reg::build_pyramid(PointCloud{}, config).ok());
  reg::IcpConfig no_levels;
  no_levels.levels.clear();
  EXPECT_FALSE(reg::build_pyramid(one, no_levels).ok());
  // One point cannot be registered: a result that says so, not a silent identity.
  auto p = reg::build_pyramid(one, config);
  ASSERT_TRUE(p.ok());
  auto r = reg::align(*p, *p, Pose::Identity(), config);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->converged);
  EXPECT_FALSE(r->message.empty());
  Pose bad = Pose::Identity();
  bad.translation().x() = std::nan("");
  EXPECT_FALSE(reg::align(*p, *p, bad, config).ok());
}

// ---------------------------------------------------------------- sessions: no overlap, empty scans

// Three living-room stations, then a classroom scan of the school floor whose (wrong) prior
// puts it in the living room: it overlaps nothing and must come back unregistered.
TEST(RegisterStations, ScanThatOverlapsNothingIsReportedNotForced) {
  auto living = test::simulate_session("living-room", 0.5);
  auto school = test::simulate_session("school-floor", 0.5);
  ASSERT_TRUE(living.ok() && school.ok());
  std::vector<reg::StationInput> stations(living->stations.begin(), living->stations.begin() + 3);
  stations.push_back({3, living->stations[3].T_world_scan_prior, "station 3 (another building)", std::nullopt});
  stations.push_back({4, living->stations[4].T_world_scan_prior, "station 4 (empty scan)", std::nullopt});
  reg::ScanLoader load = [&](std::size_t k) -> Result<PointCloud> {
    if (k == 3) return school->scan(3);  // classroom-1
    if (k == 4) return PointCloud{};
    return living->scan(k);
  };
  auto r = reg::register_stations(stations, load, reg::RegistrationConfig{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->stations.size(), 5u);
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(r->stations[static_cast<std::size_t>(k)].registered) << r->stations[static_cast<std::size_t>(k)].reason;
  EXPECT_FALSE(r->stations[3].registered);
  EXPECT_NE(r->stations[3].reason.find("overlaps no station"), std::string::npos) << r->stations[3].reason;
  EXPECT_FALSE(r->stations[4].registered);
  EXPECT_NE(r->stations[4].reason.find("empty"), std::string::npos) << r->stations[4].reason;
  EXPECT_EQ(r->registered_count(), 3u);
  for (const auto& e : r->edges) EXPECT_TRUE(e.from < 3 && e.to < 3) << e.from << "-" << e.to;
  // The attempt against station 3 is on record with its reason.
  EXPECT_TRUE(std::any_of(r->rejected.begin(), r->rejected.end(), [](const reg::OverlapEdge& e) { return e.to == 3 && !e.reason.empty(); }));

  // poses.json says the same.
  const auto doc = reg::poses_to_json(*r, "mixed", 0.004);
  EXPECT_EQ(doc["format"], "tlsbim-poses/1");
  EXPECT_EQ(doc["source"], "registration");
  EXPECT_FALSE(doc["stations"][3]["registered"].get<bool>());
  EXPECT_FALSE(doc["stations"][3].contains("T_world_scan"));
  EXPECT_TRUE(doc["stations"][0].contains("T_world_scan"));
  ASSERT_FALSE(doc["edges"].empty());
  for (const char* key : {"from", "to", "converged", "iterations", "inliers", "rmse", "overlap", "residual_rot_deg", "residual_trans_mm",
                          "kept", "information", "T_from_to"}) {
    EXPECT_TRUE(doc["edges"][0].contains(key)) << key;
  }
  EXPECT_EQ(doc["edges"][0]["information"].size(), 36u);
  EXPECT_EQ(doc["stations"][0]["T_world_scan"].size(), 16u);
}

// The wide search is sized by the odometry model: a leg whose prior is off by 50 deg and
// 1.2 m (beyond the standard +-30 deg) is found when the model expects such errors (8 deg/m
// over this 2 m leg: +-48 deg), and refused, with the reason, when it does not (1 deg/m):
// the prior is not overruled by more than it may be wrong.
TEST(RegistrationWideSearch, AFarOffPriorIsFoundWithinTheOdometryModelOnly) {
  auto session = test::simulate_session("living-room", 0.5);
  ASSERT_TRUE(session.ok()) << session.error().message;
  std::vector<reg::StationInput> stations = session->stations;
  Pose leg_error = Pose::Identity();
  leg_error.linear() = Eigen::AngleAxisd(deg_to_rad(50.0), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  leg_error.translation() = Eigen::Vector3d(0.0, 1.2, 0.0);
  const auto& T_true = session->T_world_scan_true;
  for (std::size_t k = 0; k < stations.size(); ++k) {  // exact, but for the leg from station 1 to 2
    stations[k].T_world_scan_prior = k < 2 ? T_true[k] : T_true[1] * leg_error * T_true[1].inverse() * T_true[k];
  }
  const reg::ScanLoader load = reg::make_caching_loader(session->loader(), std::size_t{1} << 30);
  reg::RegistrationConfig config;
  config.odometry_yaw_deg_per_m = 8.0;
  auto found = reg::register_stations(stations, load, config);
  ASSERT_TRUE(found.ok()) << found.error().message;
  for (std::size_t k = 0; k < stations.size(); ++k) {
    const reg::StationResult& s = found->stations[k];
    ASSERT_TRUE(s.registered) << s.name << ": " << s.reason;
    EXPECT_LT(rotation_error_deg(s.T_world_scan, T_true[k]), 0.02) << s.name;
    EXPECT_LT(translation_error_mm(s.T_world_scan, T_true[k]), 1.0) << s.name;
  }
  // With the default model (1 deg/m) the wide search from station 1 is too narrow to cross
  // the leg, so stations 2-4 start a group of their own. The groups may still be joined
  // through another pair that overlaps (here 4-1, where the guess from the two groups' frames
  // is wrong by the same leg but the room is seen whole); every station is then right, or
  // reported with the reason, never placed wrong.
  auto refused = reg::register_stations(stations, load, reg::RegistrationConfig{});
  ASSERT_TRUE(refused.ok()) << refused.error().message;
  bool crossed_by_the_chain = false;
  for (const auto& e : refused->edges) crossed_by_the_chain = crossed_by_the_chain || ((e.edge.from == 1 && e.edge.to == 2) && e.edge.method != "loop");
  EXPECT_FALSE(crossed_by_the_chain) << "the default model's wide search reached across a 50 deg, 1.2 m leg";
  for (std::size_t k = 0; k < stations.size(); ++k) {
    const reg::StationResult& s = refused->stations[k];
    if (s.registered) {
      EXPECT_LT(rotation_error_deg(s.T_world_scan, T_true[k]), 0.02) << s.name;
      EXPECT_LT(translation_error_mm(s.T_world_scan, T_true[k]), 1.0) << s.name;
    } else {
      EXPECT_NE(s.reason.find("no verified link to the anchor's group"), std::string::npos) << s.reason;
    }
  }
}

TEST(RegisterStations, LoaderErrorsBecomeReasons) {
  std::vector<reg::StationInput> stations = {{0, Pose::Identity(), "station 0", std::nullopt}, {1, Pose::Identity(), "station 1", std::nullopt}};
  reg::ScanLoader load = [](std::size_t k) -> Result<PointCloud> {
    return make_error(Errc::not_found, "scans/00" + std::to_string(k) + ".pcd: no such file");
  };
  auto r = reg::register_stations(stations, load, reg::RegistrationConfig{});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->registered_count(), 0u);
  EXPECT_NE(r->stations[1].reason.find("scans/001.pcd"), std::string::npos);
  EXPECT_FALSE(reg::register_stations({}, load, reg::RegistrationConfig{}).ok());
}

// ---------------------------------------------------------------- pose graph

// A loop of six stations with exact measurements plus one edge corrupted by 0.4 m and 6 deg:
// the corrupted edge is dropped and reported, the rest kept, the poses recovered.
TEST(PoseGraph, DropsTheContradictedEdgeAndKeepsTheRest) {
  std::vector<Pose> truth;
  for (int k = 0; k < 6; ++k) {
    const double a = k * 1.0471975511965976;
    truth.push_back(pose_from_xyz_yaw(4.0 * std::cos(a), 3.0 * std::sin(a), 1.5, a + 0.3));
  }
  std::vector<reg::PoseGraphEdge> edges;
  reg::Matrix6d info = reg::Matrix6d::Identity();
  info.topLeftCorner<3, 3>() *= 1e9;   // rad^-2, as ICP gives
  info.bottomRightCorner<3, 3>() *= 1e8;  // m^-2
  auto add = [&](int i, int j) { edges.push_back({i, j, truth[static_cast<std::size_t>(i)].inverse() * truth[static_cast<std::size_t>(j)], info}); };
  for (int k = 0; k < 6; ++k) add(k, (k + 1) % 6);
  add(0, 2);
  add(1, 4);
  add(3, 5);
  const std::size_t corrupted = edges.size();
  add(0, 3);
  edges[corrupted].T_from_to = perturbed(edges[corrupted].T_from_to, {0.4, -0.1, 0.0}, 6.0);
  std::vector<Pose> initial;
  for (int k = 0; k < 6; ++k) initial.push_back(perturbed(truth[static_cast<std::size_t>(k)], {0.02 * k, -0.01 * k, 0.003}, 0.4 * k, 0.05));
  initial[0] = truth[0];  // the anchor is the world frame
  auto r = reg::optimise_pose_graph(initial, edges, 0, reg::PoseGraphConfig{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->residuals.size(), edges.size());
  EXPECT_FALSE(r->residuals[corrupted].kept);
  EXPECT_GT(r->residuals[corrupted].translation_mm, 100.0);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    if (e == corrupted) continue;
    EXPECT_TRUE(r->residuals[e].kept) << e;
    EXPECT_LT(r->residuals[e].translation_mm, 0.01) << e;
  }
  for (int k = 0; k < 6; ++k) {
    EXPECT_LT(rotation_error_deg(r->T_world_node[static_cast<std::size_t>(k)], truth[static_cast<std::size_t>(k)]), 1e-4) << k;
    EXPECT_LT(translation_error_mm(r->T_world_node[static_cast<std::size_t>(k)], truth[static_cast<std::size_t>(k)]), 0.01) << k;
    EXPECT_TRUE(r->connected[static_cast<std::size_t>(k)]);
  }
  EXPECT_TRUE(r->T_world_node[0].isApprox(truth[0]));  // held fixed
  EXPECT_GE(r->solves, 2);
}

// A start that hangs a node on its one wrong edge: from there the robust solve takes the
// node's three right edges for the outliers and drops them. The edges a solution dropped get
// their own start, and the solution of the lower total robust cost wins: the wrong edge goes.
TEST(PoseGraph, AWrongStartingEdgeLosesToTheManyRightOnes) {
  std::vector<Pose> truth;
  for (int k = 0; k < 5; ++k) truth.push_back(pose_from_xyz_yaw(2.0 * k, 0.3 * k, 1.5, 0.2 * k));
  std::vector<reg::PoseGraphEdge> edges;
  reg::Matrix6d info = reg::Matrix6d::Identity();
  info.topLeftCorner<3, 3>() *= 1e9;
  info.bottomRightCorner<3, 3>() *= 1e8;
  auto add = [&](int i, int j) { edges.push_back({i, j, truth[static_cast<std::size_t>(i)].inverse() * truth[static_cast<std::size_t>(j)], info}); };
  for (int k = 0; k < 3; ++k) add(k, k + 1);
  add(1, 3);  // node 3 is held by more than the wrong edge
  const std::size_t wrong = edges.size();
  add(3, 4);
  edges[wrong].T_from_to = perturbed(edges[wrong].T_from_to, {0.20, 0.0, 0.0}, 0.0);  // slid 0.2 m
  add(0, 4);
  add(1, 4);
  add(2, 4);
  std::vector<Pose> initial = truth;
  initial[4] = truth[3] * edges[wrong].T_from_to;  // placed through the wrong edge, as a chain would
  auto r = reg::optimise_pose_graph(initial, edges, 0, reg::PoseGraphConfig{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_FALSE(r->residuals[wrong].kept);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    if (e != wrong) {
      EXPECT_TRUE(r->residuals[e].kept) << e;
    }
  }
  EXPECT_LT((r->T_world_node[4].translation() - truth[4].translation()).norm(), 1e-4);
  EXPECT_GE(r->solves, 2);
  // Without the second start the wrong edge stays and node 4 is 0.2 m off.
  reg::PoseGraphConfig one;
  one.max_hypotheses = 0;
  auto single = reg::optimise_pose_graph(initial, edges, 0, one);
  ASSERT_TRUE(single.ok());
  EXPECT_GT((single->T_world_node[4].translation() - truth[4].translation()).norm(), 0.1);
}

// A corridor of levelled scans whose every pair ICP tilts by 0.03 deg about the corridor's
// axis (noisy pairs do): the roll adds up along the chain, 0.3 deg at its end, unless the
// compensator's level holds each node's z axis (its sigma 0.005 deg).
TEST(PoseGraph, TheCompensatorsLevelKeepsAChainsRollFromAddingUp) {
  std::vector<Pose> truth;
  for (int k = 0; k < 11; ++k) truth.push_back(pose_from_xyz_yaw(5.0 * k, 0.0, 1.5, 0.0));
  std::vector<reg::PoseGraphEdge> edges;
  reg::Matrix6d info = reg::Matrix6d::Identity();
  info.topLeftCorner<3, 3>() *= 1e9;
  info.bottomRightCorner<3, 3>() *= 1e8;
  Pose tilt = Pose::Identity();
  tilt.linear() = Eigen::AngleAxisd(deg_to_rad(0.03), Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (int k = 0; k + 1 < 11; ++k) {
    edges.push_back({k, k + 1, truth[static_cast<std::size_t>(k)].inverse() * truth[static_cast<std::size_t>(k) + 1] * tilt, info});
  }
  const auto roll_at_end = [&](const std::vector<double>& level_sigma) {
    auto r = reg::optimise_pose_graph(truth, edges, 0, reg::PoseGraphConfig{}, level_sigma);
    EXPECT_TRUE(r.ok()) << r.error().message;
    if (!r) return 1e9;
    const Eigen::Vector3d up = r->T_world_node.back().linear() * Eigen::Vector3d::UnitZ();
    return rad_to_deg(std::acos(std::clamp(up.z(), -1.0, 1.0)));
  };
  EXPECT_NEAR(roll_at_end({}), 0.3, 0.01);
  EXPECT_LT(roll_at_end(std::vector<double>(11, deg_to_rad(0.005))), 0.01);
  // A node without a reading (levelled from its floor, say) is free as before.
  std::vector<double> partial(11, deg_to_rad(0.005));
  partial.back() = 0.0;
  EXPECT_NEAR(roll_at_end(partial), 0.03, 0.01);
}

TEST(PoseGraph, BadIndicesAreErrors) {
  const std::vector<Pose> nodes(2, Pose::Identity());
  EXPECT_FALSE(reg::optimise_pose_graph(nodes, {{0, 2, Pose::Identity(), reg::Matrix6d::Identity()}}, 0, {}).ok());
  EXPECT_FALSE(reg::optimise_pose_graph(nodes, {{0, 0, Pose::Identity(), reg::Matrix6d::Identity()}}, 0, {}).ok());
  EXPECT_FALSE(reg::optimise_pose_graph(nodes, {}, 5, {}).ok());
}

// ---------------------------------------------------------------- metrics

TEST(RegistrationMetrics, AlignsAtTheAnchorAndReportsEveryStation) {
  std::vector<Pose> truth = {pose_from_xyz_yaw(1, 2, 1.5, 0.1), pose_from_xyz_yaw(4, 2, 1.5, 0.5), pose_from_xyz_yaw(4, 6, 1.5, 2.0)};
  const Pose world_offset = pose_from_xyz_yaw(-3.0, 0.7, 0.0, 0.9);  // the registration's world is not the truth's
  std::vector<std::optional<Pose>> est;
  for (const Pose& T : truth) est.push_back(world_offset * T);
  est[1] = world_offset * perturbed(truth[1], {0.002, 0.0, 0.0}, 0.0);  // 2 mm off
  est[2].reset();                                                      // unregistered
  auto m = eval::evaluate_registration(est, truth, 0);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->stations, 3);
  EXPECT_EQ(m->registered, 2);
  EXPECT_NEAR(m->trans_err_mm_max, 2.0, 1e-6);
  EXPECT_NEAR(m->rot_err_deg_max, 0.0, 1e-6);
  EXPECT_NEAR(m->trans_err_mm_mean, 1.0, 1e-6);
  const auto j = eval::to_json(*m);
  for (const char* key : {"stations", "registered", "rot_err_deg_max", "trans_err_mm_max", "rot_err_deg_mean", "trans_err_mm_mean", "per_station"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["per_station"].size(), 3u);
  EXPECT_FALSE(j["per_station"][2]["registered"].get<bool>());
  EXPECT_FALSE(eval::evaluate_registration(est, {truth[0]}, 0).ok());
  EXPECT_FALSE(eval::evaluate_registration(est, truth, 2).ok());  // anchor not registered
}

// ---------------------------------------------------------------- the command on a session directory

using test::CliRun;
using test::run;

TEST(RegisterCommand, SessionDirectoryToCloudPosesAndMetrics) {
  const fs::path dir = fs::temp_directory_path() / ("tlsbim-register-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const CliRun demo = run("--quiet demo --scene living-room --step 1.0 --out " + dir.string());
  ASSERT_EQ(demo.exit_code, 0) << demo.output;
  const fs::path out = dir / "again";
  const CliRun r = run("--quiet register " + (dir / "session").string() + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("5/5 stations registered"), std::string::npos) << r.output;
  auto cloud = read_pcd(out / "registered.pcd");
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_GT(cloud->size(), 100000u);
  auto poses = read_json(out / "poses.json");
  ASSERT_TRUE(poses.ok());
  EXPECT_EQ((*poses)["format"], "tlsbim-poses/1");
  EXPECT_EQ((*poses)["source"], "registration");
  EXPECT_EQ((*poses)["stations"].size(), 5u);
  EXPECT_GE((*poses)["edges"].size(), 4u);
  // The grid follows the measured noise: 1 cm for the simulator's 2 mm.
  EXPECT_DOUBLE_EQ((*poses)["voxel_size"].get<double>(), 0.01);
  for (const auto& s : (*poses)["stations"]) {
    EXPECT_TRUE(s["registered"].get<bool>());
    EXPECT_TRUE(pose_from_json(s, "T_world_scan", "poses.json").ok());
  }
  auto metrics = read_json(out / "metrics.json");
  ASSERT_TRUE(metrics.ok());
  const auto& block = (*metrics)["registration"];
  EXPECT_EQ(block["stations"], 5);
  EXPECT_EQ(block["registered"], 5);
  EXPECT_LT(block["rot_err_deg_max"].get<double>(), 0.1);
  EXPECT_LT(block["trans_err_mm_max"].get<double>(), 5.0);
  EXPECT_EQ(block["per_station"].size(), 5u);
  EXPECT_TRUE((*metrics)["timing_s"].contains("registration"));

  // --voxel changes the grid; an unknown session is a one-line error.
  const CliRun coarse = run("--quiet register " + (dir / "session").string() + " --out " + (dir / "coarse").string() + " --voxel 0.05");
  ASSERT_EQ(coarse.exit_code, 0) << coarse.output;
  auto coarse_cloud = read_pcd(dir / "coarse" / "registered.pcd");
  ASSERT_TRUE(coarse_cloud.ok());
  EXPECT_LT(coarse_cloud->size(), cloud->size() * 2 / 3);
  const CliRun missing = run("register " + (dir / "no-such-session").string());
  EXPECT_NE(missing.exit_code, 0);
  const CliRun not_a_session = run("register " + out.string());
  EXPECT_NE(not_a_session.exit_code, 0);
  EXPECT_NE(not_a_session.output.find("session.json"), std::string::npos) << not_a_session.output;
  fs::remove(dir / "session" / "scans" / "002.pcd");
  const CliRun broken = run("register " + (dir / "session").string() + " --out " + (dir / "broken").string());
  EXPECT_NE(broken.exit_code, 0);
  EXPECT_NE(broken.output.find("002.pcd"), std::string::npos) << broken.output;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tlsbim

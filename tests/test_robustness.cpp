// Issue 10: registration and structure on data unlike the simulator's default, and never
// silently wrong. Each test simulates its session once (ctest runs one test per process), then
// registers, merges and models it as `tlsbim demo` does, and asserts against the scene's
// ground truth:
//   - the noisy profile (10 mm range noise, 1 deg steps, 1 deg tilt, self-returns, bowed
//     walls, dropouts) on the living room and on the trap scenes written for this issue
//     (tests/data/trap-*.yaml): every station within 0.1 deg and 10 mm, every wall, 0 false,
//     alpha <= 0.3 deg, d_w <= 2 cm, d_h <= 1 cm;
//   - the living room at four densities (0.4 to 0.14 deg): every wall at every step;
//   - the school floor at the default profile and six seeds: 30/30 within 0.02 deg and 2 mm;
//   - everywhere: no station reported registered more than 5 cm or 0.5 deg off; a station that
//     cannot be verified is reported so, with the reason.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <optional>
#include <string>
#include <cstdlib>
#include <vector>

#include "registration_sim.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/evaluation/registration_metrics.hpp"
#include "tlsbim/evaluation/structure_metrics.hpp"
#include "tlsbim/processing/brep.hpp"
#include "tlsbim/processing/structure.hpp"

namespace tlsbim {
namespace {

struct Outcome {
  std::size_t stations = 0, registered = 0, placed = 0;
  double rot_max_deg = 0.0, trans_max_mm = 0.0;            // over the registered (verified) stations
  double worst_verified_m = 0.0, worst_verified_deg = 0.0;  // the same, for the never-silently-wrong bound
  std::vector<std::string> unverified;                      // "station k: reason"
  std::vector<std::string> verification;                    // per station: how it was verified ("" when not)
  std::optional<eval::StructureMetrics> structure;
  std::vector<std::string> structure_notes;
};

Result<test::SimulatedSession> session_of(const std::string& scene, const std::string& profile, std::optional<double> step = std::nullopt,
                                          std::optional<std::uint64_t> seed = std::nullopt) {
  const std::string path = scene.rfind("trap-", 0) == 0 ? std::string(TLSBIM_TEST_DATA) + "/" + scene + ".yaml" : scene;
  return test::simulate_session(path, step, profile, seed);
}

// Registers `stations` (the session's, or reordered), merges, and models when asked; every
// estimate is carried into the truth's frame through the anchor.
Outcome run_pipeline(const test::SimulatedSession& s, const std::vector<reg::StationInput>& stations, const std::vector<std::size_t>& order,
                     bool model) {
  if (std::getenv("TLSBIM_TEST_DEBUG") != nullptr) spdlog::set_level(spdlog::level::debug);  // the stages' candidates, for a failing case
  Outcome out;
  std::vector<Pose> truth;
  for (std::size_t k : order) truth.push_back(s.T_world_scan_true[k]);
  const reg::ScanLoader load = reg::make_caching_loader([&](std::size_t k) -> Result<PointCloud> { return s.scan(order[k]); },
                                                        std::size_t{3} << 30);
  reg::RegistrationConfig config;
  auto registration = reg::register_stations(stations, load, config);
  EXPECT_TRUE(registration.ok()) << registration.error().message;
  if (!registration) return out;
  out.stations = registration->stations.size();
  std::vector<std::optional<Pose>> estimated;
  for (const auto& st : registration->stations) estimated.push_back(st.registered ? std::optional<Pose>(st.T_world_scan) : std::nullopt);
  auto metrics = eval::evaluate_registration(estimated, truth, registration->anchor);
  EXPECT_TRUE(metrics.ok()) << metrics.error().message;
  if (!metrics) return out;
  out.registered = registration->registered_count();
  out.placed = registration->placed_count();
  out.rot_max_deg = metrics->rot_err_deg_max;
  out.trans_max_mm = metrics->trans_err_mm_max;
  for (std::size_t k = 0; k < registration->stations.size(); ++k) {
    const auto& st = registration->stations[k];
    out.verification.push_back(st.registered ? st.verification : "");
    if (st.registered) {
      out.worst_verified_m = std::max(out.worst_verified_m, 1e-3 * metrics->per_station[k].trans_err_mm);
      out.worst_verified_deg = std::max(out.worst_verified_deg, metrics->per_station[k].rot_err_deg);
    } else {
      EXPECT_FALSE(st.reason.empty()) << st.name << " is not registered and no reason says why";
      out.unverified.push_back(st.name + ": " + st.reason);
    }
  }
  std::printf("registration: %zu/%zu registered (%zu placed), rotation error max %.4f deg, translation error max %.2f mm; %s\n",
              out.registered, out.stations, out.placed, out.rot_max_deg, out.trans_max_mm, registration->thresholds.summary.c_str());
  for (const auto& u : out.unverified) std::printf("  unverified: %s\n", u.c_str());
  for (std::size_t k = 0; k < registration->stations.size(); ++k) {
    const auto& e = metrics->per_station[k];
    if (registration->stations[k].registered && (e.rot_err_deg > 0.1 || e.trans_err_mm > 10.0)) {
      std::printf("  off: %s by %.3f deg, %.1f mm\n", registration->stations[k].name.c_str(), e.rot_err_deg, e.trans_err_mm);
    }
  }
  for (const auto& e : registration->edges) {
    if (!e.residual.kept) std::printf("  dropped edge %d-%d: %.3f deg, %.1f mm\n", e.from, e.to, e.residual.rotation_deg, e.residual.translation_mm);
  }
  if (!model) return out;
  auto merged = reg::merge_registered(*registration, load, config.merge_voxel_m);
  EXPECT_TRUE(merged.ok()) << merged.error().message;
  if (!merged) return out;
  std::vector<Eigen::Vector3d> positions;
  for (const auto& st : registration->stations) {
    if (st.registered) positions.push_back(st.T_world_scan.translation());
  }
  auto built = proc::extract_structure(*merged, positions, proc::StructureConfig{});
  EXPECT_TRUE(built.ok()) << built.error().message;
  if (!built) return out;
  const auto anchor = static_cast<std::size_t>(registration->anchor);
  const Pose X = eval::truth_from_estimate(registration->stations[anchor].T_world_scan, truth[anchor]);
  out.structure = eval::evaluate_structure(proc::transformed(*built, X), s.scene);
  out.structure_notes = built->notes;
  const auto& m = *out.structure;
  std::printf("structure: %zu merged points; walls %zu/%zu matched, %zu missed, %zu false; rooms %zu/%zu; delta %.3f cm, alpha %.4f deg, "
              "d_h %.3f cm, d_w %.3f cm\n",
              merged->size(), m.walls.matched, m.walls.gt, m.walls.missed, m.walls.false_positive, m.rooms.matched, m.rooms.gt, m.delta_cm_mean,
              m.alpha_deg_mean, m.dh_cm_mean, m.dw_cm_mean);
  for (const auto& n : built->notes) std::printf("  note: %s\n", n.c_str());
  for (const auto& w : m.per_wall) {
    if (w.dw_cm > 2.0 || w.alpha_deg > 0.3) std::printf("  wall %s as %s: d_w %.1f cm, alpha %.3f deg\n", w.gt.c_str(), w.model.c_str(), w.dw_cm, w.alpha_deg);
  }
  for (const auto& id : m.missed_walls) std::printf("  missed wall: %s\n", id.c_str());
  for (const auto& id : m.false_walls) std::printf("  false wall: %s\n", id.c_str());
  return out;
}

Outcome run_pipeline(const test::SimulatedSession& s, bool model) {
  std::vector<std::size_t> order(s.stations.size());
  std::iota(order.begin(), order.end(), 0);
  return run_pipeline(s, s.stations, order, model);
}

// Never silently wrong: what is reported registered is right to 5 cm and 0.5 deg.
void expect_never_silently_wrong(const Outcome& o) {
  EXPECT_LE(o.worst_verified_m, 0.05);
  EXPECT_LE(o.worst_verified_deg, 0.5);
}

void expect_registration_targets(const Outcome& o, double rot_deg, double trans_mm) {
  expect_never_silently_wrong(o);
  EXPECT_EQ(o.registered, o.stations);
  EXPECT_LE(o.rot_max_deg, rot_deg);
  EXPECT_LE(o.trans_max_mm, trans_mm);
}

// The structure targets on noisy data: every wall, none false, alpha <= 0.3 deg,
// d_w <= 2 cm, d_h <= 1 cm.
void expect_structure_targets(const Outcome& o, double alpha_deg, double dw_cm, double dh_cm) {
  ASSERT_TRUE(o.structure.has_value());
  const auto& m = *o.structure;
  EXPECT_EQ(m.walls.matched, m.walls.gt);
  EXPECT_EQ(m.walls.false_positive, 0u);
  EXPECT_LE(m.alpha_deg_mean, alpha_deg);
  EXPECT_LE(m.dw_cm_mean, dw_cm);
  EXPECT_LE(m.dh_cm_mean, dh_cm);
}

// Alpha within 0.2 deg: measured 0.172 deg with the pilaster's and the protrusion's short faces
// aligned with the storey's axes where their fit cannot tell them apart (3 of 16), 0.221 deg
// without; the 45 and 60 deg walls keep their own directions (they vote for no axis).
TEST(NoisyProfile, LivingRoomRegistersAndModelsWithinTheTargets) {
  auto s = session_of("living-room", "noisy");
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, true);
  expect_registration_targets(o, 0.1, 10.0);
  expect_structure_targets(o, 0.2, 2.0, 1.0);
}

TEST(NoisyProfile, TrapOneDoorRegistersAndModelsWithinTheTargets) {
  auto s = session_of("trap-one-door", "noisy");
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, true);
  expect_registration_targets(o, 0.1, 10.0);
  expect_structure_targets(o, 0.3, 2.0, 1.0);
}

TEST(NoisyProfile, TrapTwinOfficesRegistersEveryStationAndModelsWithinTheTargets) {
  auto s = session_of("trap-twin-offices", "noisy");
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, true);
  expect_registration_targets(o, 0.1, 10.0);
  expect_structure_targets(o, 0.3, 2.0, 1.0);
}

// The corridor's ends 6 and 5 m from the nearest stations at 1 deg steps: the ceiling there is
// sampled in rings ~0.3 m apart, so the top view stops up to 0.6 m short of the end walls and
// runs jagged at the corners, and the room behind the north wall shows that wall's far face.
// Measured: 8/8 walls, 0 false, alpha 0.037 deg, d_w 0.28 cm. Before the structure looked
// beyond the top view (refit_beyond_the_top_view) and dropped whole unbacked runs: 7/8, the
// east wall missed ("too few planar patches"), d_w 10.2 cm.
TEST(NoisyProfile, TrapFarEndCorridorModelsEveryWall) {
  auto s = session_of("trap-far-end-corridor", "noisy");
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, true);
  expect_registration_targets(o, 0.1, 10.0);
  expect_structure_targets(o, 0.3, 2.0, 1.0);
}

// A corridor with few features along its axis: what cannot be pinned along the corridor is
// reported unverified (with its reason), and what is reported registered is right. The bridge
// 2-3 has a slide 0.48 m along the axis with more inliers and only 6 points in the other
// scan's free space: the odometry, 1.7 sigmas from the match and 6.2 from the slide, refutes
// it (RegistrationConfig::uniqueness_prior_sigmas), so all 6 are registered: measured worst
// 0.023 deg, 6.7 mm, within the 0.1 deg and 10 mm since line-like neighbourhoods get
// no PCA normal (NormalConfig::min_spread); 14.6 mm before, every 5 m leg some 5 mm short.
TEST(NoisyProfile, TrapLongCorridorIsRightOrReportedUnverified) {
  auto s = session_of("trap-long-corridor", "noisy");
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, true);
  expect_never_silently_wrong(o);
  EXPECT_EQ(o.registered, o.stations);
  expect_registration_targets(o, 0.1, 10.0);
  // The pilaster's 0.5 m front, seen at 73 deg from two stations in four columns each, was
  // taken for mixed pixels and its wall lost (7/8) until a plane needed one side only; then
  // its 0.21 m east side stood 3.24 deg off (alpha 0.407 deg) until a wall's direction
  // uncertainty came from its inliers' spread (2.7 deg one sigma), not its length (1.0 deg).
  // Measured: 8/8, 0 false, alpha 0.002 deg, d_w 0.15 cm, d_h 0.02 cm.
  expect_structure_targets(o, 0.3, 2.0, 1.0);
  // Each station says how it is tied in: in a cycle of edges with the anchor (station 0), or
  // past the bridge 2-3, whose match is unique, and in a cycle beyond it.
  ASSERT_EQ(o.verification.size(), 6u);
  for (std::size_t k = 0; k < 6; ++k) {
    std::printf("  station %zu: %s\n", k, o.verification[k].c_str());
    SCOPED_TRACE("station " + std::to_string(k) + ": " + o.verification[k]);
    if (k == 0) {
      EXPECT_EQ(o.verification[k], "the anchor (world frame)");
    } else {
      EXPECT_TRUE(o.verification[k].find("in a cycle of edges with the anchor") != std::string::npos ||
                  o.verification[k].find("whose match is unique") != std::string::npos);
    }
  }
}

// The uniqueness check of a bridge edge: a restart that slides 0.5 m along the corridor
// keeps as many inliers (it trades the points near one end for those near the other) but
// moves the cabinet into seen-empty space; it must not make the bridge ambiguous. With the
// noisy profile's steps, tilt and self-returns at 2 mm range noise, 1 of 6 stations was
// registered before the check counted free-space violations.
TEST(Verification, ACorridorSlideIntoFreeSpaceDoesNotMakeTheBridgeAmbiguous) {
  auto path = sim::find_scene(std::string(TLSBIM_TEST_DATA) + "/trap-long-corridor.yaml");
  ASSERT_TRUE(path.ok()) << path.error().message;
  auto scene = sim::load_scene(*path);
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  ASSERT_TRUE(sim::apply_scanner_profile("noisy", scene->scanner).ok());
  scene->scanner.range_noise = 0.002;
  const std::uint64_t seed = scene->seed;
  auto s = test::simulate_session(std::move(scene).value(), seed);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, false);
  expect_never_silently_wrong(o);
  EXPECT_EQ(o.registered, o.stations);
  EXPECT_LE(o.trans_max_mm, 10.0);
}

// The school floor on the noisy profile: 30/30 within the 0.1 deg and 10 mm
// (measured 0.055 deg, 5.3 mm). Its structure: every wall, none false, d_w 0.29 cm (measured).
// The corridor's north-west corner is 6 m from the nearest station at 1 deg steps: the top view
// draws the north wall's last metre askew, and its band reaches the classroom's face behind
// the wall; that line is the north wall's end (StructureConfig::wall_end_max_angle_deg), not
// a wall of its own, which was a false wall and a north wall 0.9 m short before.
TEST(NoisyProfile, SchoolFloorRegistersEveryStationAndFindsEveryWall) {
  auto s = session_of("school-floor", "noisy");
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, true);
  expect_never_silently_wrong(o);
  expect_registration_targets(o, 0.1, 10.0);
  ASSERT_TRUE(o.structure.has_value());
  EXPECT_EQ(o.structure->walls.matched, o.structure->walls.gt);
  EXPECT_EQ(o.structure->walls.false_positive, 0u);
  EXPECT_LE(o.structure->alpha_deg_mean, 0.3);
  EXPECT_LE(o.structure->dw_cm_mean, 2.0);
  EXPECT_LE(o.structure->dh_cm_mean, 1.0);
}

// The twin offices with the stations in another order: office B's stations come before the
// corridor that links them to office A, so a group must wait for its link instead of being lost.
TEST(StationOrder, TwinOfficesInAnotherOrderAreAllPlacedRight) {
  auto s = session_of("trap-twin-offices", "default");
  ASSERT_TRUE(s.ok()) << s.error().message;
  std::vector<std::size_t> order(s->stations.size());
  std::iota(order.begin(), order.end(), 0);
  std::reverse(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(order.size() / 2));  // the first half backwards
  std::rotate(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(order.size() / 3), order.end());
  std::vector<reg::StationInput> stations;
  for (std::size_t k = 0; k < order.size(); ++k) {
    reg::StationInput in = s->stations[order[k]];
    in.index = static_cast<int>(k);
    stations.push_back(in);
  }
  const Outcome o = run_pipeline(*s, stations, order, false);
  expect_registration_targets(o, 0.02, 2.0);
}

// A wall that steps out 0.12 m half way along (tests/data/trap-stepped-wall.yaml), the step's
// face turned away from both stations: the two halves stay two walls, each within 2 cm of its
// width, and the outline closes across the step as an unobserved face, said so; the truth's
// step counts as missed, never as found. Before: one line 2 deg askew through both halves, or
// the shorter half dropped in silence and the other drawn 4 m long (4/6, d_w 51 cm).
// Measured: default 5/6, d_w 0.37 cm, alpha 0.002 deg; noisy 5/6, d_w 0.41 cm, alpha 0.06 deg.
class SteppedWall : public ::testing::TestWithParam<const char*> {};

TEST_P(SteppedWall, AStepNoStationFacesIsClosedUnobservedAndSaid) {
  auto s = session_of("trap-stepped-wall", GetParam());
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, true);
  expect_registration_targets(o, 0.1, 10.0);
  ASSERT_TRUE(o.structure.has_value());
  const auto& m = *o.structure;
  EXPECT_EQ(m.walls.gt, 6u);
  EXPECT_EQ(m.walls.matched, 5u);
  EXPECT_EQ(m.walls.false_positive, 0u);
  EXPECT_EQ(m.missed_walls, std::vector<std::string>{"room/w2"});
  EXPECT_EQ(m.unobserved_walls.size(), 1u);
  for (const auto& w : m.per_wall) {
    SCOPED_TRACE(w.gt);
    EXPECT_LE(w.dw_cm, 2.0);
    EXPECT_LE(w.alpha_deg, 0.3);
  }
  EXPECT_TRUE(std::any_of(o.structure_notes.begin(), o.structure_notes.end(),
                          [](const std::string& n) { return n.find("faces away from every station") != std::string::npos; }));
}

INSTANTIATE_TEST_SUITE_P(Profiles, SteppedWall, ::testing::Values("default", "noisy"));

// The same room with a third station north of the step, facing it: the step is a wall like
// the others. Measured: 6/6, d_w 0.03 cm, alpha 0.006 deg.
TEST(SteppedWall, AStepAStationFacesIsAWall) {
  auto path = sim::find_scene(std::string(TLSBIM_TEST_DATA) + "/trap-stepped-wall.yaml");
  ASSERT_TRUE(path.ok()) << path.error().message;
  auto scene = sim::load_scene(*path);
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  scene->stations.push_back({4.00, 3.20, std::nullopt});
  const std::uint64_t seed = scene->seed;
  auto s = test::simulate_session(std::move(scene).value(), seed);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, true);
  expect_registration_targets(o, 0.1, 10.0);
  expect_structure_targets(o, 0.3, 2.0, 1.0);
  EXPECT_TRUE(o.structure->unobserved_walls.empty());
}

class DensitySweep : public ::testing::TestWithParam<double> {};

// The living room from 0.4 deg (sparser than the default) to 0.14 deg (twice its density):
// every wall at every step, with the same accuracy.
TEST_P(DensitySweep, LivingRoomFindsEveryWallAtEveryStep) {
  auto s = session_of("living-room", "default", GetParam());
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, true);
  expect_registration_targets(o, 0.02, 2.0);
  ASSERT_TRUE(o.structure.has_value());
  const auto& m = *o.structure;
  EXPECT_EQ(m.walls.matched, m.walls.gt);
  EXPECT_EQ(m.walls.false_positive, 0u);
  EXPECT_EQ(m.rooms.matched, m.rooms.gt);
  EXPECT_LE(m.alpha_deg_mean, 0.3);
  EXPECT_LE(m.dw_cm_mean, 1.0);
  EXPECT_LE(m.dh_cm_mean, 0.5);
}

INSTANTIATE_TEST_SUITE_P(Steps, DensitySweep, ::testing::Values(0.4, 0.28, 0.2, 0.14), [](const auto& param_info) {
  return "step_" + std::to_string(static_cast<int>(param_info.param * 100 + 0.5)) + "_centidegrees";
});

class SchoolSeeds : public ::testing::TestWithParam<std::uint64_t> {};

// The default profile's accuracy at the default seed (23) and five others: the stops, the
// odometry and the noise all follow the seed.
TEST_P(SchoolSeeds, ThirtyOfThirtyWithinTwoHundredthsOfADegreeAndTwoMillimetres) {
  auto s = session_of("school-floor", "default", std::nullopt, GetParam());
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Outcome o = run_pipeline(*s, false);
  expect_registration_targets(o, 0.02, 2.0);
}

INSTANTIATE_TEST_SUITE_P(Seeds, SchoolSeeds, ::testing::Values(23u, 1u, 2u, 3u, 4u, 5u));

// Bad input: two scans of places that share nothing. Neither is forced onto the other.
TEST(BadInput, TwoScansWithNoOverlapAreReportedNotForced) {
  auto corridor = session_of("trap-long-corridor", "default");
  auto office = session_of("trap-twin-offices", "default");
  ASSERT_TRUE(corridor.ok() && office.ok());
  std::vector<reg::StationInput> stations = {corridor->stations[0], office->stations[2]};
  stations[0].index = 0;
  stations[1].index = 1;
  stations[1].name = "station 1";
  const reg::ScanLoader load = [&](std::size_t k) -> Result<PointCloud> { return k == 0 ? corridor->scan(0) : office->scan(2); };
  auto r = reg::register_stations(stations, load, reg::RegistrationConfig{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->registered_count(), 1u);
  const auto& lost = r->stations[r->stations[0].registered ? 1 : 0];
  EXPECT_FALSE(lost.registered);
  EXPECT_NE(lost.reason.find("station"), std::string::npos) << lost.reason;
  std::printf("no overlap: %s\n", lost.reason.c_str());
}

// Bad input: a session whose priors are all identity (no odometry). It says so, and places by
// the global match only what that match verifies.
TEST(BadInput, PriorsAllIdentityAreSaidAndNothingIsPlacedOnAGuess) {
  auto s = session_of("living-room", "default", 0.4);
  ASSERT_TRUE(s.ok()) << s.error().message;
  std::vector<reg::StationInput> stations = s->stations;
  for (auto& st : stations) st.T_world_scan_prior = Pose::Identity();
  auto r = reg::register_stations(stations, s->loader(), reg::RegistrationConfig{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  bool said = false;
  for (const auto& n : r->notes) said = said || n.find("carries no odometry") != std::string::npos;
  EXPECT_TRUE(said);
  std::vector<std::optional<Pose>> estimated;
  for (const auto& st : r->stations) estimated.push_back(st.registered ? std::optional<Pose>(st.T_world_scan) : std::nullopt);
  auto metrics = eval::evaluate_registration(estimated, s->T_world_scan_true, r->anchor);
  ASSERT_TRUE(metrics.ok()) << metrics.error().message;
  std::printf("identity priors: %d/%d registered, rotation error max %.4f deg, translation error max %.2f mm\n", metrics->registered,
              metrics->stations, metrics->rot_err_deg_max, metrics->trans_err_mm_max);
  EXPECT_LE(metrics->rot_err_deg_max, 0.5);
  EXPECT_LE(metrics->trans_err_mm_max, 50.0);
  for (const auto& st : r->stations) {
    if (!st.registered) {
      EXPECT_FALSE(st.reason.empty()) << st.name;
    }
  }
}

// The structure stage on a cloud nobody conditioned (another tool's registration, say): the
// noisy profile's raw scans at their true poses, the platform's self-return ring at every
// station included, and a dark floor that returned one point in 10 (as on the real scans of
// issue 10, where the ring outweighed the floor). The ring is a horizontal layer 0.55 m below
// the head, never the floor; without the guard (self_return_radius_m = 0) it is taken for it.
TEST(SelfReturns, TheRingAtTheScannersFootIsNeverTheFloor) {
  auto s = session_of("living-room", "noisy");
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_TRUE(s->scene.scanner.self_returns.has_value());
  PointCloud cloud_world;
  std::vector<Eigen::Vector3d> stations;
  std::size_t ring = 0;
  for (std::size_t k = 0; k < s->T_world_scan_true.size(); ++k) {
    const PointCloud scan = s->scan(k);
    for (const auto& p : scan.points) ring += p.norm() < 1.0f ? 1u : 0u;
    const PointCloud world = transformed(scan, s->T_world_scan_true[k]);
    for (std::size_t i = 0; i < world.size(); ++i) {
      if (world.points[i].z() < 0.1f && i % 10 != 0) continue;  // the dark floor
      cloud_world.push_back(world.points[i], world.intensity[i]);
    }
    stations.push_back(s->T_world_scan_true[k].translation());
  }
  ASSERT_GT(ring, 1000u) << "the scans hold no self-returns to test against";
  proc::StructureConfig unguarded;
  unguarded.self_return_radius_m = 0.0;
  auto probe = proc::extract_structure(cloud_world, stations, unguarded);
  ASSERT_TRUE(probe.ok()) << probe.error().message;
  ASSERT_FALSE(probe->rooms.empty());
  std::printf("without the guard the floor is found at z = %.4f m\n", probe->rooms[0].floor_z);
  EXPECT_GT(std::abs(probe->rooms[0].floor_z - s->scene.rooms[0].floor), 0.3) << "the test's cloud does not tempt the structure stage";
  auto model = proc::extract_structure(cloud_world, stations, proc::StructureConfig{});
  ASSERT_TRUE(model.ok()) << model.error().message;
  ASSERT_EQ(model->rooms.size(), 1u);
  const double truth_floor = s->scene.rooms[0].floor;
  std::printf("self-returns: %zu ring points; floor found at z = %.4f m (truth %.2f m)\n", ring, model->rooms[0].floor_z, truth_floor);
  for (const auto& n : model->notes) std::printf("  note: %s\n", n.c_str());
  EXPECT_NEAR(model->rooms[0].floor_z, truth_floor, 0.01);
  const eval::StructureMetrics m = eval::evaluate_structure(*model, s->scene);
  EXPECT_EQ(m.walls.matched, m.walls.gt);
  EXPECT_EQ(m.walls.false_positive, 0u);
}

}  // namespace
}  // namespace tlsbim

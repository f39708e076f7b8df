// Issue 13's recognisers on the living room at the default profile (cloud at the true poses,
// the stage measured alone): every tagged item found and placed, measured against the truth
// with the paper's d, P, mu and t. Candidates from the FM records the demo would write.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include <algorithm>
#include <filesystem>

#include "furniture_candidates.hpp"
#include "ifc_readers.hpp"
#include "registration_sim.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/evaluation/furniture_metrics.hpp"
#include "tlsbim/furniture/recognise.hpp"
#include "tlsbim/processing/structure.hpp"
#include "tlsbim/simulators/scene_mesh.hpp"

namespace tlsbim {
namespace {

TEST(FurnitureAccuracy, LivingRoom) {
  if (std::getenv("TLSBIM_TEST_DEBUG") != nullptr) spdlog::set_level(spdlog::level::debug);  // the recognisers' regions, for a failing case
  auto session = test::simulate_session(std::string(TLSBIM_SCENE_DIR) + "/living-room.yaml");
  ASSERT_TRUE(session.ok()) << session.error().message;
  const auto [cloud_world, stations] = test::merge_at_true_poses(*session);
  auto model = proc::extract_structure(cloud_world, stations);
  ASSERT_TRUE(model.ok()) << model.error().message;
  const std::vector<furn::Candidate> candidates = test::candidates_of(session->scene, *model);
  const furn::FurnitureResult found = furn::recognise_furniture(cloud_world, *model, stations, candidates);
  std::vector<eval::PlacedItem> placed;
  for (const auto& p : found.placed) placed.push_back({p.fm_id, p.T_world_item});
  const eval::FurnitureMetrics m = eval::evaluate_furniture(placed, session->scene);
  std::printf("living-room furniture: %zu/%zu placed, %zu missed in %.2f s; mean d %.2f cm, P %.1f %%, mu %.2f deg, t %.2f cm "
              "(paper: 1.45 cm, 87.5 %%, 4.43 deg, 1.56 cm)\n",
              m.matched, m.gt, m.missed, found.seconds, m.d_cm_mean, m.p_pct_mean, m.mu_deg_mean, m.t_cm_mean);
  for (const auto& r : m.rows) std::printf("  %-4s %-8s d %.2f cm  P %5.1f %%  mu %6.2f deg  t %.2f cm\n", r.fm_id.c_str(), r.cls.c_str(), r.d_cm, r.p_pct, r.mu_deg, r.t_cm);
  for (const auto& p : found.placed) std::printf("  placed %-4s fit d %.2f cm P %.1f %%: %s\n", p.fm_id.c_str(), p.d_cm, p.p_pct, p.how.c_str());
  for (const auto& n : found.notes) std::printf("  note: %s\n", n.c_str());
  // Issue 13's targets: every tagged item found, 0 false, no flips; mean d <= 0.5 cm, P >= 99 %,
  // mu <= 0.5 deg, |t| <= 0.5 cm.
  EXPECT_EQ(m.matched, m.gt);
  EXPECT_EQ(m.missed, 0u);
  EXPECT_EQ(m.false_positive, 0u);
  EXPECT_LE(m.d_cm_mean, 0.5);
  EXPECT_GE(m.p_pct_mean, 99.0);
  EXPECT_LE(m.mu_deg_mean, 0.5);
  EXPECT_LE(m.t_cm_mean, 0.5);
  for (const auto& r : m.rows) EXPECT_LT(r.mu_deg, 10.0) << r.fm_id << ": flipped";

  // Issue 14: the placed furniture in model.ifc, each item with its model's mesh, read back by
  // web-ifc and IFC++ with every item's triangles.
  std::vector<proc::IfcFurnitureItem> items;
  for (const auto& p : found.placed) {
    const auto c = std::find_if(candidates.begin(), candidates.end(), [&](const furn::Candidate& k) { return k.item.fm_id == p.fm_id; });
    items.push_back({p.fm_id, p.tag, p.cls, p.model, p.room, p.T_world_item, c->model.mesh, p.d_cm, p.p_pct, p.score});
  }
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "tlsbim-test-furniture-ifc";
  std::filesystem::create_directories(dir);
  test::expect_ifc_read_back(*model, items, dir / "living-room.ifc");
}

}  // namespace
}  // namespace tlsbim

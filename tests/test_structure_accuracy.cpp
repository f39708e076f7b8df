// Issue 3's accuracy targets on both built-in scenes at the default scanner density and
// noise: every ground-truth wall, room and column found, no false walls; mean delta
// <= 0.5 cm, alpha <= 0.3 deg, d_h <= 0.5 cm, d_w <= 1.0 cm. The cloud is merged from the
// true station poses so that the structure stage is measured alone (registration has its
// own targets). One test per scene: ctest runs every test in its own process.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>

#include "registration_sim.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/evaluation/opening_metrics.hpp"
#include "tlsbim/evaluation/structure_metrics.hpp"
#include "tlsbim/processing/brep.hpp"
#include "furniture_candidates.hpp"
#include "ifc_readers.hpp"
#include "tlsbim/evaluation/furniture_metrics.hpp"
#include "tlsbim/furniture/recognise.hpp"
#include "tlsbim/processing/openings.hpp"
#include "tlsbim/processing/regularise.hpp"
#include "tlsbim/processing/structure.hpp"

namespace tlsbim {
namespace {

struct Simulated {
  sim::Scene scene;
  PointCloud cloud_world;
  std::vector<Eigen::Vector3d> stations;
};

// The scans `tlsbim demo` takes (same poses and per-station seeds), merged at the true poses.
Simulated simulate(const std::string& name) {
  if (std::getenv("TLSBIM_TEST_DEBUG") != nullptr) spdlog::set_level(spdlog::level::debug);  // the stages' candidates, for a failing case
  Simulated s;
  auto session = test::simulate_session(std::string(TLSBIM_SCENE_DIR) + "/" + name + ".yaml");
  EXPECT_TRUE(session.ok()) << session.error().message;
  if (!session) return s;
  s.scene = session->scene;
  s.cloud_world.reserve(session->simulation->simulator().pattern().rays() * session->T_world_scan_true.size());
  for (std::size_t k = 0; k < session->T_world_scan_true.size(); ++k) {
    const Pose& T_world_scan = session->T_world_scan_true[k];
    s.cloud_world.append(transformed(session->scan(k), T_world_scan));
    s.stations.push_back(T_world_scan.translation());
  }
  return s;
}

std::filesystem::path ifc_dir() {
  const auto dir = std::filesystem::temp_directory_path() / "tlsbim-test-structure-ifc";
  std::filesystem::create_directories(dir);
  return dir;
}

void expect_targets(const Simulated& s, const proc::BuildingModel& model) {
  const eval::StructureMetrics m = eval::evaluate_structure(model, s.scene);
  std::printf("%s: %zu points; rooms %zu/%zu; walls %zu/%zu matched, %zu missed, %zu false; columns %zu/%zu, %zu false\n",
              s.scene.name.c_str(), s.cloud_world.size(), m.rooms.matched, m.rooms.gt, m.walls.matched, m.walls.gt,
              m.walls.missed, m.walls.false_positive, m.columns.matched, m.columns.gt, m.columns.false_positive);
  std::printf("%s: mean delta %.3f cm, alpha %.4f deg, d_h %.4f cm, d_w %.4f cm (paper: 0.84, 0.77, 0.80, 1.29)\n",
              s.scene.name.c_str(), m.delta_cm_mean, m.alpha_deg_mean, m.dh_cm_mean, m.dw_cm_mean);
  for (const auto& r : m.per_wall) {
    std::printf("  %-18s %-16s delta %.3f cm  alpha %.4f deg  d_h %.3f cm  d_w %.3f cm\n", r.gt.c_str(), r.model.c_str(),
                r.delta_cm, r.alpha_deg, r.dh_cm, r.dw_cm);
  }
  for (const auto& n : model.notes) std::printf("  note: %s\n", n.c_str());
  EXPECT_EQ(m.rooms.matched, m.rooms.gt);
  EXPECT_EQ(m.rooms.false_positive, 0u);
  EXPECT_EQ(m.walls.matched, m.walls.gt);
  EXPECT_EQ(m.walls.missed, 0u);
  EXPECT_EQ(m.walls.false_positive, 0u);
  EXPECT_EQ(m.columns.matched, m.columns.gt);
  EXPECT_EQ(m.columns.false_positive, 0u);
  EXPECT_LE(m.delta_cm_mean, 0.5);
  EXPECT_LE(m.alpha_deg_mean, 0.3);
  EXPECT_LE(m.dh_cm_mean, 0.5);
  EXPECT_LE(m.dw_cm_mean, 1.0);
  for (const auto& r : m.per_column) EXPECT_LT(r.center_cm, 1.0) << r.gt;
  for (const auto& room : model.rooms) {
    const proc::TopologyReport t = proc::check_topology(room.brep, static_cast<int>(room.columns.size()));
    EXPECT_TRUE(t.ok()) << room.id << ": " << (t.problems.empty() ? "Euler-Poincare " + std::to_string(t.euler_poincare) : t.problems.front());
  }
  ::testing::Test::RecordProperty("delta_cm_mean", std::to_string(m.delta_cm_mean));
  ::testing::Test::RecordProperty("alpha_deg_mean", std::to_string(m.alpha_deg_mean));
  ::testing::Test::RecordProperty("dh_cm_mean", std::to_string(m.dh_cm_mean));
  ::testing::Test::RecordProperty("dw_cm_mean", std::to_string(m.dw_cm_mean));
}

// Issue 12's opening targets: every opening found with its type and state, none false; doors
// d_c, d_h, d_w <= 1 cm; windows d_c <= 3 cm (the curtained one's hidden side is occluded,
// not guessed). The B-Reps with their openings cut in still pass the topology check.
eval::OpeningMetrics expect_openings(const Simulated& s, proc::BuildingModel& model) {
  const proc::OpeningsResult found = proc::find_openings(s.cloud_world, s.stations, model);
  const eval::OpeningMetrics m = eval::evaluate_openings(model, s.scene);
  std::printf("%s: openings %zu/%zu matched, %zu missed, %zu false in %.2f s; mean d_c %.2f cm, d_h %.2f cm, d_w %.2f cm (paper: 14.54, 0.67, 30.0)\n",
              s.scene.name.c_str(), m.matched, m.gt, m.missed, m.false_positive, found.seconds, m.dc_cm_mean, m.dh_cm_mean, m.dw_cm_mean);
  for (const auto& r : m.rows) {
    std::printf("  %-4s %-7s %-6s as %-4s %-7s %-6s d_c %.2f cm  d_h %.2f cm  d_w %.2f cm\n", r.gt.c_str(), r.gt_type.c_str(),
                r.gt_state.c_str(), r.model.c_str(), r.type.c_str(), r.state.c_str(), r.dc_cm, r.dh_cm, r.dw_cm);
  }
  for (const auto& id : m.missed_ids) std::printf("  missed: %s\n", id.c_str());
  for (const auto& id : m.false_ids) {
    for (const auto& o : model.openings) {
      if (o.id == id) {
        std::printf("  false: %s %s on %s, u %.2f..%.2f m, v %.2f..%.2f m\n", id.c_str(), proc::to_string(o.type), o.wall.c_str(), o.u0,
                    o.u1, o.v0, o.v1);
      }
    }
  }
  EXPECT_EQ(m.matched, m.gt);
  EXPECT_EQ(m.false_positive, 0u);
  EXPECT_EQ(m.type_wrong, 0u);
  EXPECT_EQ(m.state_wrong, 0u);
  for (const auto& r : m.rows) {
    if (r.gt_type == "window") {
      EXPECT_LE(r.dc_cm, 3.0) << r.gt;
    } else {
      EXPECT_LE(r.dc_cm, 1.0) << r.gt;
      EXPECT_LE(r.dh_cm, 1.0) << r.gt;
      EXPECT_LE(r.dw_cm, 1.0) << r.gt;
    }
  }
  for (const auto& room : model.rooms) {
    const proc::TopologyReport t = proc::check_topology(room.brep, static_cast<int>(room.columns.size()));
    EXPECT_TRUE(t.ok()) << room.id << " with openings: " << (t.problems.empty() ? "Euler-Poincare " + std::to_string(t.euler_poincare) : t.problems.front());
  }
  ::testing::Test::RecordProperty("openings_dc_cm_mean", std::to_string(m.dc_cm_mean));
  return m;
}

TEST(StructureAccuracy, LivingRoom) {
  const Simulated s = simulate("living-room");
  ASSERT_GE(s.cloud_world.size(), 5'000'000u);
  auto model = proc::extract_structure(s.cloud_world, s.stations);
  ASSERT_TRUE(model.ok()) << model.error().message;
  expect_targets(s, model.value());
  ASSERT_EQ(model->rooms.size(), 1u);
  EXPECT_EQ(model->rooms[0].stations.size(), 5u);
  EXPECT_TRUE(model->volumetric_walls.empty());
  const eval::OpeningMetrics openings = expect_openings(s, model.value());
  EXPECT_EQ(openings.gt, 3u);
  test::expect_ifc_read_back(model.value(), {}, ifc_dir() / "living-room.ifc");  // issue 14
}

TEST(StructureAccuracy, SchoolFloor) {
  const Simulated s = simulate("school-floor");
  auto model = proc::extract_structure(s.cloud_world, s.stations);
  ASSERT_TRUE(model.ok()) << model.error().message;
  expect_targets(s, model.value());
  // Shared walls seen from both sides: 5 onto the corridor, 4 between classrooms, 0.15 m.
  EXPECT_EQ(model->volumetric_walls.size(), 9u);
  for (const auto& v : model->volumetric_walls) EXPECT_NEAR(v.thickness, 0.15, 0.01) << v.face_a << " | " << v.face_b;
  const eval::OpeningMetrics openings = expect_openings(s, model.value());
  EXPECT_EQ(openings.gt, 20u);  // 5 doors, 15 windows
  // Each door is seen from the corridor and from its classroom: one opening on both faces of
  // the volumetric wall, linking the two rooms; the connectivity graph is the corridor's star.
  std::size_t doors_on_both_faces = 0;
  for (const auto& o : model->openings) {
    if (o.type != proc::Opening::Type::door) continue;
    doors_on_both_faces += o.faces.size() == 2 && o.rooms.size() == 2;
  }
  EXPECT_EQ(doors_on_both_faces, 5u);
  EXPECT_EQ(model->room_links.size(), 5u);
  std::printf("school-floor: %zu doors on both faces, %zu room links\n", doors_on_both_faces, model->room_links.size());

  // Regularisation (issue 12): the 15 facade windows share one sill and one head height, one
  // width and one height (within 1 mm); within each classroom their spacing is equal (2 mm).
  // The truth spaces them equally in a classroom and differently across classrooms, so no
  // spacing constraint may join two classrooms.
  const auto spread = [&](const proc::BuildingModel& m, const char* what) {
    std::vector<double> sill, head, width, height;
    std::map<std::string, std::vector<double>> left_by_wall;
    for (const auto& o : m.openings) {
      if (o.type != proc::Opening::Type::window) continue;
      const proc::Wall* wall = nullptr;
      for (const auto& w : m.walls) {
        if (w.id == o.wall) wall = &w;
      }
      const double z0 = proc::wall_floor_z(m, *wall);
      sill.push_back(z0 + o.v0);
      head.push_back(z0 + o.v1);
      width.push_back(o.width());
      height.push_back(o.height());
      left_by_wall[o.wall].push_back(o.u0);
    }
    const auto range = [](const std::vector<double>& v) { return 1000.0 * (*std::max_element(v.begin(), v.end()) - *std::min_element(v.begin(), v.end())); };
    double spacing_mm = 0.0;
    for (auto& [w, lefts] : left_by_wall) {
      std::sort(lefts.begin(), lefts.end());
      std::vector<double> gaps;
      for (std::size_t k = 1; k < lefts.size(); ++k) gaps.push_back(lefts[k] - lefts[k - 1]);
      if (gaps.size() > 1) spacing_mm = std::max(spacing_mm, range(gaps));
    }
    std::printf("%s: 15 windows: sill range %.2f mm, head %.2f mm, width %.2f mm, height %.2f mm; spacing within a classroom %.2f mm\n", what,
                range(sill), range(head), range(width), range(height), spacing_mm);
    return std::array<double, 5>{range(sill), range(head), range(width), range(height), spacing_mm};
  };
  ASSERT_EQ(openings.matched, 20u);
  spread(model.value(), "before regularisation");
  const proc::RegularisationReport report = proc::regularise_openings(model.value());
  std::printf("regularisation: bandwidth %.3f m, %zu constraints applied, %zu dropped\n", report.bandwidth, report.applied.size(), report.dropped.size());
  for (const auto& c : report.applied) std::printf("  applied: %s\n", c.c_str());
  for (const auto& c : report.dropped) std::printf("  dropped: %s\n", c.c_str());
  const auto after = spread(model.value(), "after regularisation");
  EXPECT_LE(after[0], 1.0);
  EXPECT_LE(after[1], 1.0);
  EXPECT_LE(after[2], 1.0);
  EXPECT_LE(after[3], 1.0);
  EXPECT_LE(after[4], 2.0);
  for (const auto& c : report.applied) {
    if (c.rfind("spacing", 0) != 0) continue;
    // Both pairs of a spacing constraint lie in one classroom's wall.
    std::set<std::string> walls;
    for (const auto& o : model->openings) {
      if (c.find(" " + o.id + "-") != std::string::npos || c.find("-" + o.id + " ") != std::string::npos ||
          c.find("-" + o.id, c.size() - o.id.size() - 1) != std::string::npos) {
        walls.insert(o.wall);
      }
    }
    EXPECT_EQ(walls.size(), 1u) << c;
  }
  const eval::OpeningMetrics regularised = eval::evaluate_openings(model.value(), s.scene);
  std::printf("after regularisation: mean d_c %.3f cm, d_h %.3f cm, d_w %.3f cm\n", regularised.dc_cm_mean, regularised.dh_cm_mean, regularised.dw_cm_mean);
  EXPECT_EQ(regularised.matched, 20u);
  for (const auto& room : model->rooms) EXPECT_TRUE(proc::check_topology(room.brep, static_cast<int>(room.columns.size())).ok()) << room.id;
  test::expect_ifc_read_back(model.value(), {}, ifc_dir() / "school-floor.ifc");  // issue 14

  // Issue 13 on the same cloud: the 54 tagged items. The target is all 54; what is
  // asserted here is what the recognisers reach today (the star chairs, the corner wardrobes
  // and the square baskets are still missed, docs/furniture.md), so that it cannot slip back.
  const furn::FurnitureResult found = furn::recognise_furniture(s.cloud_world, *model, s.stations, test::candidates_of(s.scene, *model));
  std::vector<eval::PlacedItem> placed;
  for (const auto& p : found.placed) placed.push_back({p.fm_id, p.T_world_item});
  const eval::FurnitureMetrics fm = eval::evaluate_furniture(placed, s.scene);
  std::string missed;
  for (const auto& id : fm.missed_ids) missed += " " + id;
  std::printf("school-floor furniture: %zu/%zu matched, %zu false in %.1f s; mean d %.2f cm, P %.1f %%, mu %.2f deg, t %.2f cm; missed%s\n", fm.matched, fm.gt,
              fm.false_positive, found.seconds, fm.d_cm_mean, fm.p_pct_mean, fm.mu_deg_mean, fm.t_cm_mean, missed.c_str());
  for (const auto& r : fm.rows) {
    if (r.t_cm > 1.0 || r.mu_deg > 1.0) std::printf("  %-4s %-8s d %.2f cm  P %5.1f %%  mu %6.2f deg  t %.2f cm\n", r.fm_id.c_str(), r.cls.c_str(), r.d_cm, r.p_pct, r.mu_deg, r.t_cm);
  }
  EXPECT_EQ(fm.gt, 54u);
  EXPECT_GE(fm.matched, 52u);
  EXPECT_EQ(fm.false_positive, 0u);
  EXPECT_LE(fm.d_cm_mean, 0.5);
  EXPECT_LE(fm.mu_deg_mean, 0.5);
  EXPECT_LE(fm.t_cm_mean, 0.5);
  for (const auto& r : fm.rows) EXPECT_LT(r.mu_deg, 10.0) << r.fm_id << ": flipped";
}

}  // namespace
}  // namespace tlsbim

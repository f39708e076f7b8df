// Issue 12's opening stage on a scene written for it (tests/data/openings-room.yaml): a
// recessed window without molding, two windows of different sizes in one wall, a passage
// without a leaf, a closed door in a wall seen from one side only; a wardrobe in front of a
// wall and a picture on one are not openings. At the default density and on the noisy
// profile. The cloud is merged at the true poses (the stage is measured alone).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <array>
#include <map>

#include "registration_sim.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/evaluation/opening_metrics.hpp"
#include "tlsbim/processing/brep.hpp"
#include "tlsbim/processing/model_io.hpp"
#include "tlsbim/processing/openings.hpp"
#include "tlsbim/processing/regularise.hpp"
#include "tlsbim/processing/structure.hpp"

namespace tlsbim {
namespace {

const std::string kScene = std::string(TLSBIM_TEST_DATA) + "/openings-room.yaml";

struct Modelled {
  sim::Scene scene;
  proc::BuildingModel model;
  proc::OpeningsResult openings;
  proc::RegularisationReport regularisation;
  eval::OpeningMetrics metrics;
};

Modelled model_of(const std::string& profile, const std::string& scene = kScene) {
  Modelled out;
  if (std::getenv("TLSBIM_TEST_DEBUG") != nullptr) spdlog::set_level(spdlog::level::debug);  // the stage's candidates, for a failing case
  auto session = test::simulate_session(scene, std::nullopt, profile);
  EXPECT_TRUE(session.ok()) << session.error().message;
  if (!session) return out;
  out.scene = session->scene;
  auto [cloud_world, stations] = test::merge_at_true_poses(*session);
  auto model = proc::extract_structure(cloud_world, stations);
  EXPECT_TRUE(model.ok()) << model.error().message;
  if (!model) return out;
  out.model = std::move(model).value();
  out.openings = proc::find_openings(cloud_world, stations, out.model);
  out.regularisation = proc::regularise_openings(out.model);
  out.metrics = eval::evaluate_openings(out.model, out.scene);
  std::printf("  regularisation bandwidth %.3f m\n", out.regularisation.bandwidth);
  for (const auto& c : out.regularisation.applied) std::printf("  regularised: %s\n", c.c_str());
  for (const auto& c : out.regularisation.dropped) std::printf("  dropped: %s\n", c.c_str());
  std::printf("%s (%s): %zu points; openings %zu/%zu matched, %zu missed, %zu false in %.2f s\n", out.scene.name.c_str(),
              profile.empty() ? "default" : profile.c_str(), cloud_world.size(), out.metrics.matched, out.metrics.gt,
              out.metrics.missed, out.metrics.false_positive, out.openings.seconds);
  for (const auto& r : out.metrics.rows) {
    std::printf("  %-3s %-7s %-6s as %-3s %-7s %-6s d_c %.2f cm  d_h %.2f cm  d_w %.2f cm\n", r.gt.c_str(), r.gt_type.c_str(),
                r.gt_state.c_str(), r.model.c_str(), r.type.c_str(), r.state.c_str(), r.dc_cm, r.dh_cm, r.dw_cm);
  }
  for (const auto& id : out.metrics.false_ids) std::printf("  false: %s\n", id.c_str());
  for (const auto& n : out.model.notes) std::printf("  note: %s\n", n.c_str());
  return out;
}

const proc::Opening* opening_of(const proc::BuildingModel& model, const std::string& id) {
  for (const auto& o : model.openings) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

// Every opening found with its type and state, nothing else; the wardrobe and the picture are
// occluded or occupied wall, not empty.
void expect_all_found(const Modelled& m, double max_dc_cm, double max_size_cm) {
  EXPECT_EQ(m.metrics.gt, 5u);
  EXPECT_EQ(m.metrics.matched, m.metrics.gt);
  EXPECT_EQ(m.metrics.false_positive, 0u);
  EXPECT_EQ(m.metrics.type_wrong, 0u);
  EXPECT_EQ(m.metrics.state_wrong, 0u);
  for (const auto& r : m.metrics.rows) {
    EXPECT_LE(r.dc_cm, max_dc_cm) << r.gt;
    EXPECT_LE(r.dw_cm, max_size_cm) << r.gt;
    EXPECT_LE(r.dh_cm, max_size_cm) << r.gt;
  }
  for (const auto& room : m.model.rooms) {
    const proc::TopologyReport t = proc::check_topology(room.brep, static_cast<int>(room.columns.size()));
    EXPECT_TRUE(t.ok()) << room.id;
  }
}

class OpeningsRoom : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { default_ = new Modelled(model_of("")); }
  static void TearDownTestSuite() { delete default_; }
  static Modelled* default_;
};
Modelled* OpeningsRoom::default_ = nullptr;

TEST_F(OpeningsRoom, EveryOpeningFoundAtTheDefaultDensity) {
  expect_all_found(*default_, 1.0, 1.0);
}

TEST_F(OpeningsRoom, FramesAndRoomsAreWhatTheWallsShow) {
  const Modelled& m = *default_;
  std::map<std::string, const proc::Opening*> by_truth;
  for (const auto& r : m.metrics.rows) by_truth[r.gt] = opening_of(m.model, r.model);
  ASSERT_EQ(by_truth.size(), 5u);
  // Molded openings show the molding's profile, the bare ones their reveal (Fig. 9, 10).
  EXPECT_TRUE(by_truth["W2"]->molding);
  EXPECT_TRUE(by_truth["W3"]->molding);
  EXPECT_TRUE(by_truth["D2"]->molding);
  EXPECT_FALSE(by_truth["W1"]->molding);
  EXPECT_EQ(by_truth["W1"]->top, proc::Opening::Side::recess);
  EXPECT_FALSE(by_truth["P1"]->molding);
  // A closed leaf a little behind the face (the simulator sets it 2 cm back).
  EXPECT_NEAR(by_truth["D2"]->leaf_depth, 0.02, 0.01);
  // Two windows in one wall keep their own sizes: regularisation gives them no shape in common.
  EXPECT_GT(by_truth["W2"]->width() - by_truth["W3"]->width(), 0.7);
  for (const auto& c : by_truth["W2"]->constraints) {
    EXPECT_EQ(c.find("same"), std::string::npos) << c;
    EXPECT_EQ(c.find("aligned"), std::string::npos) << c;  // the truth has neither sill nor head in common
  }
  // Nobody scanned the store: the passage leads out of the hall into no modelled room.
  ASSERT_EQ(m.model.rooms.size(), 1u);
  EXPECT_EQ(by_truth["P1"]->rooms, std::vector<std::string>{m.model.rooms[0].id});
  EXPECT_TRUE(m.model.room_links.empty());
  // Every opening is a pocket in the hall's B-Rep: 5 faces each (reveals, sill or threshold, pane).
  int opening_faces = 0;
  for (const auto& f : m.model.rooms[0].brep.faces) opening_faces += f.kind == proc::BRep::FaceKind::opening;
  EXPECT_EQ(opening_faces, 3 * 5 + 2 * 4);  // windows: jambs, head, sill, pane; doors and passages: no sill
  // The OBJ shows the holes: its wall triangles cover the wall faces less their openings.
  const TriangleMesh mesh = proc::model_mesh(m.model);
  double wall_area = 0.0;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    if (mesh.materials[t] != static_cast<std::uint8_t>(proc::BRep::FaceKind::wall)) continue;
    const Eigen::Vector3i& tri = mesh.triangles[t];
    const Eigen::Vector3d a = mesh.vertices[static_cast<std::size_t>(tri[0])].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[static_cast<std::size_t>(tri[1])].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[static_cast<std::size_t>(tri[2])].cast<double>();
    wall_area += 0.5 * (b - a).cross(c - a).norm();
  }
  double expected = 0.0;
  for (const auto& w : m.model.walls) expected += w.width * w.height;
  for (const auto& o : m.model.openings) expected -= o.width() * o.height();
  EXPECT_NEAR(wall_area, expected, 0.01 * expected);
}

TEST(OpeningsRoomNoisy, EveryDoorAndWindowFoundWithin3cm) {
  const Modelled m = model_of("noisy");
  expect_all_found(m, 3.0, 6.0);
}

// The built-in scenes on the noisy profile (10 mm, 1 deg steps, 1 deg tilt, self-returns):
// every door and window still found, d_c <= 3 cm.
void expect_found_within(const Modelled& m, double max_dc_cm) {
  EXPECT_EQ(m.metrics.matched, m.metrics.gt);
  EXPECT_EQ(m.metrics.false_positive, 0u);
  for (const auto& r : m.metrics.rows) EXPECT_LE(r.dc_cm, max_dc_cm) << r.gt;
}

// Sparser (0.5 deg, 10 mm, tilted, self-returns, dropouts) and denser (0.14 deg) than the
// default: the same openings, no false ones.
TEST(OpeningsRoomProfiles, SparseAndDense) {
  for (const char* profile : {"sparse", "dense"}) {
    const Modelled m = model_of(profile);
    EXPECT_EQ(m.metrics.gt, 5u) << profile;
    EXPECT_EQ(m.metrics.matched, 5u) << profile;
    EXPECT_EQ(m.metrics.false_positive, 0u) << profile;
    EXPECT_EQ(m.metrics.type_wrong, 0u) << profile;
    for (const auto& r : m.metrics.rows) EXPECT_LE(r.dc_cm, std::string(profile) == "dense" ? 1.0 : 3.0) << profile << " " << r.gt;
  }
}

TEST(OpeningsNoisy, LivingRoom) {
  const Modelled m = model_of("noisy", "living-room");
  EXPECT_EQ(m.metrics.gt, 3u);
  expect_found_within(m, 3.0);
}

TEST(OpeningsNoisy, SchoolFloor) {
  const Modelled m = model_of("noisy", "school-floor");
  EXPECT_EQ(m.metrics.gt, 20u);
  expect_found_within(m, 3.0);
}

// Rougher than the noisy profile (15 mm at 1 degree, 2 degree tilt): a closed leaf 2 cm
// behind the face is within a cell's noise there (the set-back test pools the cells around),
// and an open leaf's points near its hinge lie farther off its line than the angle allows
// (the noise across it counts). The living room's doors were a passage and a miss.
TEST(OpeningsRough, EveryOpeningWithItsTypeAndState) {
  for (const std::string& scene : {kScene, std::string("living-room")}) {
    const Modelled m = model_of("rough", scene);
    EXPECT_EQ(m.metrics.gt, scene == kScene ? 5u : 3u) << scene;
    EXPECT_EQ(m.metrics.matched, m.metrics.gt) << scene;
    EXPECT_EQ(m.metrics.false_positive, 0u) << scene;
    EXPECT_EQ(m.metrics.type_wrong, 0u) << scene;
    EXPECT_EQ(m.metrics.state_wrong, 0u) << scene;
    for (const auto& r : m.metrics.rows) EXPECT_LE(r.dc_cm, 3.0) << scene << " " << r.gt;
  }
}

// A synthetic wall (4 m x 2.5 m, points every 5 mm) with a gap through its whole height,
// framed by reveals on both sides: an opening there would cut the wall in two, so it is
// explained in the notes and not modelled; the same gap stopping 0.5 m under the ceiling
// is a passage.
proc::BuildingModel one_wall_model() {
  proc::BuildingModel model;
  model.noise_sigma = 0.002;
  model.point_spacing_p90 = 0.005;
  proc::Room room;
  room.id = "r";
  room.outline = {{0, 0}, {4, 0}, {4, 3}, {0, 3}};
  room.floor_plane = {0, 0, 1, 0};
  room.ceiling_plane = {0, 0, -1, 2.5};
  room.ceiling_z = 2.5;
  room.stations = {0};
  proc::Wall wall;
  wall.id = "r/w0";
  wall.room = "r";
  wall.plane = {0, 1, 0, 0};
  wall.start = {0, 0};
  wall.end = {4, 0};
  wall.width = 4;
  wall.height = 2.5;
  model.walls.push_back(wall);
  room.walls = {0};
  model.rooms.push_back(room);
  return model;
}

PointCloud wall_with_gap(double gap_top) {
  PointCloud cloud;
  for (double u = 0.0025; u < 4.0; u += 0.005) {
    for (double v = 0.0025; v < 2.5; v += 0.005) {
      if (u > 1.5 && u < 2.5 && v < gap_top) continue;
      cloud.push_back(Eigen::Vector3f(static_cast<float>(u), 0.0f, static_cast<float>(v)), 0.5f);
    }
  }
  // The reveals: the gap's sides through the wall (y behind the face), and its head.
  for (double v = 0.0025; v < gap_top; v += 0.005) {
    for (double w = 0.0125; w < 0.15; w += 0.005) {
      for (const double u : {1.5, 2.5}) cloud.push_back(Eigen::Vector3f(static_cast<float>(u), static_cast<float>(-w), static_cast<float>(v)), 0.5f);
    }
  }
  for (double u = 1.5; gap_top < 2.5 && u < 2.5; u += 0.005) {
    for (double w = 0.0125; w < 0.15; w += 0.005) cloud.push_back(Eigen::Vector3f(static_cast<float>(u), static_cast<float>(-w), static_cast<float>(gap_top)), 0.5f);
  }
  return cloud;
}

TEST(OpeningsInput, NoStationOrNoPointsIsANoteNotACrash) {
  proc::BuildingModel model = one_wall_model();
  model.rooms[0].stations.clear();
  PointCloud cloud;
  for (int i = 0; i < 400; ++i) cloud.push_back(Eigen::Vector3f(0.01f * static_cast<float>(i), 0.0f, 1.0f), 0.5f);
  // No station in the room: nothing can tell an empty region from an occluded one.
  const proc::OpeningsResult none = proc::find_openings(cloud, {}, model);
  EXPECT_TRUE(model.openings.empty());
  ASSERT_EQ(none.images.size(), 1u);
  ASSERT_FALSE(model.notes.empty());
  EXPECT_NE(model.notes.back().find("no station stands in front of it"), std::string::npos) << model.notes.back();
  // No points at all near the wall.
  model.notes.clear();
  model.rooms[0].stations = {0};
  (void)proc::find_openings(PointCloud{}, {Eigen::Vector3d(2, 1.5, 1.5)}, model);
  EXPECT_TRUE(model.openings.empty());
  ASSERT_FALSE(model.notes.empty());
  EXPECT_NE(model.notes.back().find("no points near its plane"), std::string::npos) << model.notes.back();
}

TEST(OpeningsInput, AnOpeningThatWouldCutTheWallInTwoIsANote) {
  const std::vector<Eigen::Vector3d> stations = {{2.0, 2.0, 1.5}};
  proc::BuildingModel cut = one_wall_model();
  const proc::OpeningsResult images = proc::find_openings(wall_with_gap(2.5), stations, cut);
  ASSERT_EQ(images.images.size(), 1u);
  std::array<int, 4> counts{};
  for (const auto l : images.images[0].labels) ++counts[l];
  std::printf("  cells: unseen %d, occupied %d, empty %d, occluded %d (cell %.3f m)\n", counts[0], counts[1], counts[2], counts[3], images.images[0].cell);
  EXPECT_TRUE(cut.openings.empty());
  bool explained = false;
  for (const auto& n : cut.notes) explained = explained || n.find("would cut the wall in two") != std::string::npos;
  EXPECT_TRUE(explained);
  for (const auto& n : cut.notes) std::printf("  note: %s\n", n.c_str());
  // The same gap with a lintel: a passage, its B-Rep pocket closed.
  proc::BuildingModel passage = one_wall_model();
  (void)proc::find_openings(wall_with_gap(2.0), stations, passage);
  ASSERT_EQ(passage.openings.size(), 1u);
  EXPECT_EQ(passage.openings[0].type, proc::Opening::Type::passage);
  EXPECT_NEAR(passage.openings[0].u0, 1.5, 0.01);
  EXPECT_NEAR(passage.openings[0].u1, 2.5, 0.01);
  EXPECT_NEAR(passage.openings[0].v1, 2.0, 0.01);
}

}  // namespace
}  // namespace tlsbim

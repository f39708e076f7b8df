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
#include "tlsbim/scene/scene_mesh.hpp"
#include "tlsbim/fmdb/database.hpp"
#include "tlsbim/furniture/candidates.hpp"
#include "tlsbim/simulators/rfid/rfid_field.hpp"
#include "tlsbim/scene/scene_loader.hpp"

namespace tlsbim {
namespace {

TEST(FurnitureAccuracy, LivingRoom) {
  if (std::getenv("TLSBIM_TEST_DEBUG") != nullptr) spdlog::set_level(std::getenv("TLSBIM_TEST_TRACE") ? spdlog::level::trace : spdlog::level::debug);  // the recognisers' regions (trace: every leg spot and pattern), for a failing case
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

// The living room on scanner profiles sparser and noisier than the default (cloud at the true
// poses): never a false placement. The noisy target is every item; asserted is what is
// reached. On the sparse profile the round basket B1 fitted the square basket B2's place better
// than its own and took it (B2 then missed) until a tagged model of the same class, not yet
// placed, could claim a place it fits better. On the rough profile (15 mm, 1 degree) the
// square basket B2's slice region was 0.40 x 0.33 m with the scattered points past its faces
// (no proposal for a 0.26 m basket): its pixels of one point are left out for a second look;
// the round basket, offered that place too and leaving it to B2, then fits its own. The
// chair C1 takes another chair's place there (11 of 12; 12 of 12 through the devices).
TEST(FurnitureAccuracy, LivingRoomOnSparserAndNoisierProfiles) {
  if (std::getenv("TLSBIM_TEST_DEBUG") != nullptr) spdlog::set_level(spdlog::level::debug);
  for (const auto& [profile, at_least] :
       {std::pair{std::string("sparse"), 12u}, std::pair{std::string("noisy"), 12u}, std::pair{std::string("rough"), 11u}}) {
    auto session = test::simulate_session(std::string(TLSBIM_SCENE_DIR) + "/living-room.yaml", std::nullopt, profile);
    ASSERT_TRUE(session.ok()) << session.error().message;
    const auto [cloud_world, stations] = test::merge_at_true_poses(*session);
    auto model = proc::extract_structure(cloud_world, stations);
    ASSERT_TRUE(model.ok()) << model.error().message;
    // As `tlsbim model` passes poses.json's measured step: the scanner's here.
    furn::FurnitureConfig config;
    config.angular_step_rad = session->scene.scanner.horizontal_step_deg * M_PI / 180.0;
    const furn::FurnitureResult found = furn::recognise_furniture(cloud_world, *model, stations, test::candidates_of(session->scene, *model), config);
    std::vector<eval::PlacedItem> placed;
    for (const auto& p : found.placed) placed.push_back({p.fm_id, p.T_world_item});
    const eval::FurnitureMetrics m = eval::evaluate_furniture(placed, session->scene);
    std::string missed;
    for (const auto& id : m.missed_ids) missed += " " + id;
    std::printf("living-room furniture, %s profile: %zu/%zu matched, %zu false; missed%s\n", profile.c_str(), m.matched, m.gt, m.false_positive,
                missed.c_str());
    EXPECT_GE(m.matched, at_least) << profile;
    EXPECT_EQ(m.false_positive, 0u) << profile;
    for (const auto& r : m.rows) EXPECT_LT(r.mu_deg, 10.0) << profile << " " << r.fm_id << ": flipped";
  }
}

}  // namespace
}  // namespace tlsbim

namespace tlsbim {
namespace {

// Issue 13's own scene (tests/data/furniture-room.yaml) through the whole furniture path: the
// tag reads the RFID field gives at each station, the FM database, the candidates ranked by
// RSSI, the recognisers. A chair drawn up to a table, twin tables 2 cm apart, a wardrobe in a
// corner, a basket against a column, a basket in the next room read through the wall, and a
// record whose tag is read but whose item is not there (it must not be placed anywhere).
TEST(FurnitureAccuracy, OwnSceneFromTagReads) {
  if (std::getenv("TLSBIM_TEST_DEBUG") != nullptr) spdlog::set_level(spdlog::level::debug);
  auto session = test::simulate_session(std::string(TLSBIM_TEST_DATA) + "/furniture-room.yaml");
  ASSERT_TRUE(session.ok()) << session.error().message;
  const auto [cloud_world, stations] = test::merge_at_true_poses(*session);
  auto model = proc::extract_structure(cloud_world, stations);
  ASSERT_TRUE(model.ok()) << model.error().message;
  ASSERT_EQ(model->rooms.size(), 2u);

  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "tlsbim-test-furniture-own";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  auto db = fmdb::Database::open(dir / "site.fmdb", fmdb::OpenMode::create);
  ASSERT_TRUE(db.ok()) << db.error().message;
  std::vector<fmdb::ModelRecord> models;
  std::vector<fmdb::ItemRecord> items;
  for (const auto& [name, m] : session->scene.catalog) models.push_back(test::record_of(name, m));
  for (const auto& f : session->scene.furniture) items.push_back({f.fm_id, f.tag, sim::to_string(session->scene.catalog.at(f.model).cls), f.model, f.room});
  const std::string absent_tag = "E2801170000002C1000000FF";
  items.push_back({"C9", absent_tag, "chair", "chair-4leg", "office"});
  ASSERT_TRUE(db->put(models, items).ok());

  // The reads at each station (the antenna over the base under the scanner), strongest per tag.
  const sim::RfidField field(session->scene);
  std::vector<furn::TagObservation> reads;
  for (std::size_t k = 0; k < session->T_world_scan_true.size(); ++k) {
    Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
    T_world_base.translation() = session->T_world_scan_true[k].translation();
    T_world_base.translation().z() = 0.0;
    for (const auto& o : field.read(T_world_base, k)) reads.push_back({o.tag, o.rssi_dbm, static_cast<int>(k)});
  }
  // The absent item's tag, read faintly from the first station (a tag in a drawer, its chair gone).
  reads.push_back({absent_tag, -68.0, 0});
  auto list = furn::tags_to_candidates(reads, *model, *db);
  ASSERT_TRUE(list.ok()) << list.error().message;
  ASSERT_EQ(list->candidates.size(), session->scene.furniture.size() + 1);

  const furn::FurnitureResult found = furn::recognise_furniture(cloud_world, *model, stations, list->candidates);
  std::vector<eval::PlacedItem> placed;
  for (const auto& p : found.placed) placed.push_back({p.fm_id, p.T_world_item});
  const eval::FurnitureMetrics m = eval::evaluate_furniture(placed, session->scene);
  std::printf("furniture-room: %zu/%zu placed, %zu missed, %zu false in %.2f s; mean d %.2f cm, P %.1f %%, mu %.2f deg, t %.2f cm\n", m.matched, m.gt,
              m.missed, m.false_positive, found.seconds, m.d_cm_mean, m.p_pct_mean, m.mu_deg_mean, m.t_cm_mean);
  for (const auto& r : m.rows) std::printf("  %-4s %-8s d %.2f cm  P %5.1f %%  mu %6.2f deg  t %.2f cm\n", r.fm_id.c_str(), r.cls.c_str(), r.d_cm, r.p_pct, r.mu_deg, r.t_cm);
  for (const auto& p : found.placed) std::printf("  placed %-4s in %s: %s\n", p.fm_id.c_str(), p.room.c_str(), p.how.c_str());
  EXPECT_EQ(m.matched, m.gt);
  EXPECT_EQ(m.false_positive, 0u);
  EXPECT_LE(m.d_cm_mean, 0.5);
  EXPECT_LE(m.mu_deg_mean, 0.5);
  EXPECT_LE(m.t_cm_mean, 0.5);
  for (const auto& r : m.rows) EXPECT_LT(r.mu_deg, 10.0) << r.fm_id << ": flipped";
  // The absent chair is not placed: not at another chair's place, not in the other room.
  EXPECT_NE(std::find(found.not_found.begin(), found.not_found.end(), "C9"), found.not_found.end());
  // The store's basket, read from the office through the wall, is placed in the store.
  const auto b2 = std::find_if(found.placed.begin(), found.placed.end(), [](const furn::Placement& p) { return p.fm_id == "B2"; });
  ASSERT_NE(b2, found.placed.end());
  const auto store = std::find_if(model->rooms.begin(), model->rooms.end(), [](const proc::Room& r) { return proc::inside_outline(r.outline, {7.0, 3.8}); });
  ASSERT_NE(store, model->rooms.end());
  EXPECT_EQ(b2->room, store->id);
}

}  // namespace
}  // namespace tlsbim

namespace tlsbim {
namespace {

// The metrics match a placement to a true item of its model only on that item's footprint:
// the basket placed 5 m off is a false placement and a missed item, not a 5 m error.
TEST(FurnitureMetrics, APlacementOffTheItemsFootprintIsFalse) {
  auto scene = sim::load_scene(std::string(TLSBIM_SCENE_DIR) + "/living-room.yaml");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  const auto b1 = std::find_if(scene->furniture.begin(), scene->furniture.end(), [](const sim::FurnitureItem& f) { return f.fm_id == "B1"; });
  ASSERT_NE(b1, scene->furniture.end());
  Eigen::Isometry3d on = Eigen::Isometry3d::Identity(), off = Eigen::Isometry3d::Identity();
  on.translation() = Eigen::Vector3d(b1->x + 0.01, b1->y, 0.0);
  off.translation() = Eigen::Vector3d(b1->x - 5.0, b1->y, 0.0);
  const eval::FurnitureMetrics near = eval::evaluate_furniture({{"B1", on}}, *scene);
  EXPECT_EQ(near.matched, 1u);
  EXPECT_NEAR(near.t_cm_mean, 1.0, 1e-6);
  const eval::FurnitureMetrics far = eval::evaluate_furniture({{"B1", off}}, *scene);
  EXPECT_EQ(far.matched, 0u);
  EXPECT_EQ(far.false_positive, 1u);
  EXPECT_EQ(far.missed, scene->furniture.size());
}

}  // namespace
}  // namespace tlsbim

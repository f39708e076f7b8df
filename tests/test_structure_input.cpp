// Bad input to the structure stage: a clear error, or a model that says what it could not
// find; never a crash, never a silently empty model.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tlsbim/common/random.hpp"
#include "tlsbim/processing/brep.hpp"
#include "tlsbim/processing/structure.hpp"

namespace tlsbim::proc {
namespace {

void add_square(PointCloud& c, double z, double size, Rng& rng) {
  for (double x = 0.01; x < size; x += 0.02) {
    for (double y = 0.01; y < size; y += 0.02) {
      c.push_back(Eigen::Vector3f(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z + 0.001 * rng.normal())), 0.5f);
    }
  }
}

void add_wall_x0(PointCloud& c, double size, double height, Rng& rng) {
  for (int i = 0; i < 100000; ++i) {
    c.push_back(Eigen::Vector3f(static_cast<float>(0.001 * rng.normal()), static_cast<float>(rng.uniform(0, size)),
                                static_cast<float>(rng.uniform(0, height))), 0.5f);
  }
}

const std::vector<Eigen::Vector3d> kStation{{2.0, 2.0, 1.5}};

std::string error_of(const PointCloud& c, const std::vector<Eigen::Vector3d>& stations = kStation) {
  auto model = extract_structure(c, stations);
  return model.ok() ? std::string("no error") : model.error().message;
}

TEST(StructureInput, EmptyCloud) { EXPECT_NE(error_of(PointCloud{}).find("empty"), std::string::npos); }

TEST(StructureInput, OnePoint) {
  PointCloud c;
  c.push_back({1, 2, 3}, 0.5f);
  EXPECT_NE(error_of(c).find("only 1 points"), std::string::npos) << error_of(c);
}

TEST(StructureInput, NaNs) {
  Rng rng(1);
  PointCloud c;
  add_square(c, 0.0, 4.0, rng);
  c.points[10].x() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(error_of(c).find("1 of"), std::string::npos) << error_of(c);
  EXPECT_NE(error_of(c).find("NaN"), std::string::npos);
}

TEST(StructureInput, NoFloor) {
  Rng rng(2);
  PointCloud c;
  add_wall_x0(c, 4.0, 2.5, rng);
  EXPECT_NE(error_of(c).find("no floor and ceiling found"), std::string::npos) << error_of(c);
}

TEST(StructureInput, NoStations) {
  Rng rng(3);
  PointCloud c;
  add_square(c, 0.0, 4.0, rng);
  EXPECT_NE(error_of(c, {}).find("no scan stations"), std::string::npos);
}

// Floor, ceiling and one wall: the room's outline comes from the ceiling, the one wall is
// fitted, and the model says which walls it has no points for.
TEST(StructureInput, SingleWallGivesAModelThatSaysWhatIsMissing) {
  Rng rng(4);
  PointCloud c;
  add_square(c, 0.0, 4.0, rng);
  add_square(c, 2.5, 4.0, rng);
  add_wall_x0(c, 4.0, 2.5, rng);
  auto model = extract_structure(c, kStation);
  ASSERT_TRUE(model.ok()) << model.error().message;
  ASSERT_EQ(model->rooms.size(), 1u);
  ASSERT_EQ(model->walls.size(), 4u);
  std::size_t measured = 0, observed = 0;
  for (const auto& w : model->walls) {
    measured += w.inliers > 0 ? 1u : 0u;
    observed += w.observed ? 1u : 0u;
    EXPECT_EQ(w.observed, w.inliers > 0) << w.id << ": a line no surface backs is an unobserved boundary, not a wall";
  }
  EXPECT_EQ(measured, 1u);
  EXPECT_EQ(observed, 1u);
  EXPECT_TRUE(model->volumetric_walls.empty());
  std::size_t unmeasured_notes = 0;
  for (const auto& n : model->notes) unmeasured_notes += n.find("has no fitted plane") != std::string::npos ? 1u : 0u;
  EXPECT_EQ(unmeasured_notes, 3u);
  EXPECT_NEAR(model->rooms[0].ceiling_z - model->rooms[0].floor_z, 2.5, 0.005);
  EXPECT_TRUE(check_topology(model->rooms[0].brep, 0).ok());
}

TEST(StructureInput, StationOutsideTheScanIsNoted) {
  Rng rng(5);
  PointCloud c;
  add_square(c, 0.0, 4.0, rng);
  add_square(c, 2.5, 4.0, rng);
  auto model = extract_structure(c, {{2.0, 2.0, 1.5}, {50.0, 50.0, 1.5}});
  ASSERT_TRUE(model.ok()) << model.error().message;
  bool noted = false;
  for (const auto& n : model->notes) noted = noted || n.find("station 1") != std::string::npos;
  EXPECT_TRUE(noted);
}

}  // namespace
}  // namespace tlsbim::proc

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/mesh.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/pcl_conversion.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/pose.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("tlsbim-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

PointCloud sample_cloud(bool normals) {
  PointCloud c;
  for (int i = 0; i < 100; ++i) {
    c.push_back(Eigen::Vector3f(0.1f * static_cast<float>(i), -0.2f * static_cast<float>(i), 1.5f), static_cast<float>(i) / 100.0f);
    if (normals) c.normals.push_back(Eigen::Vector3f::UnitZ());
  }
  return c;
}

TEST(PointCloud, TransformMovesPointsAndRotatesNormals) {
  const PointCloud cloud_scan = sample_cloud(true);
  const Pose T_world_scan = pose_from_xyz_yaw(1.0, 2.0, 0.0, M_PI / 2);
  const PointCloud cloud_world = transformed(cloud_scan, T_world_scan);
  ASSERT_EQ(cloud_world.size(), cloud_scan.size());
  EXPECT_NEAR(cloud_world.points[10].x(), 1.0 + 2.0, 1e-5);  // (1, -2) rotated by 90 deg is (2, 1)
  EXPECT_NEAR(cloud_world.points[10].y(), 2.0 + 1.0, 1e-5);
  EXPECT_NEAR(cloud_world.normals[10].z(), 1.0, 1e-6);
}

TEST(PointCloud, AppendDropsNormalsUnlessBothHaveThem) {
  PointCloud a = sample_cloud(true);
  a.append(sample_cloud(true));
  EXPECT_EQ(a.normals.size(), 200u);
  a.append(sample_cloud(false));
  EXPECT_TRUE(a.normals.empty());
  EXPECT_EQ(a.size(), 300u);
  EXPECT_TRUE(is_consistent(a));
}

TEST(PclConversion, RoundTripKeepsEveryField) {
  const PointCloud c = sample_cloud(true);
  const PointCloud back = from_pcl(*to_pcl_xyzi_normal(c));
  ASSERT_EQ(back.size(), c.size());
  ASSERT_TRUE(back.has_normals());
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(back.points[i], c.points[i]);
    EXPECT_EQ(back.intensity[i], c.intensity[i]);
  }
  EXPECT_EQ(from_pcl(*to_pcl_xyz(c)).size(), c.size());
}

TEST(PcdIo, BinaryRoundTripWithAndWithoutNormals) {
  const fs::path dir = temp_dir("pcd");
  for (const bool normals : {false, true}) {
    const PointCloud c = sample_cloud(normals);
    const fs::path path = dir / (normals ? "n.pcd" : "p.pcd");
    ASSERT_TRUE(write_pcd(path, c).ok());
    auto back = read_pcd(path);
    ASSERT_TRUE(back.ok()) << back.error().message;
    ASSERT_EQ(back->size(), c.size());
    EXPECT_EQ(back->has_normals(), normals);
    EXPECT_EQ(back->points[42], c.points[42]);
    EXPECT_EQ(back->intensity[42], c.intensity[42]);
  }
  // No temporary file is left behind.
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().extension(), ".pcd") << e.path();
  fs::remove_all(dir);
}

TEST(PcdIo, BadInputGetsAClearError) {
  const fs::path dir = temp_dir("pcd-bad");
  auto missing = read_pcd(dir / "nope.pcd");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, Errc::not_found);
  EXPECT_NE(missing.error().message.find("nope.pcd"), std::string::npos);

  std::ofstream(dir / "garbage.pcd") << "this is not a point cloud\n";
  auto garbage = read_pcd(dir / "garbage.pcd");
  ASSERT_FALSE(garbage.ok());
  EXPECT_NE(garbage.error().message.find("garbage.pcd"), std::string::npos);

  // A real header over a file cut short, as after a crash mid-write.
  ASSERT_TRUE(write_pcd(dir / "whole.pcd", sample_cloud(false)).ok());
  const std::string whole = read_text_file(dir / "whole.pcd").value();
  std::ofstream(dir / "cut.pcd", std::ios::binary) << whole.substr(0, whole.size() / 2);
  auto cut = read_pcd(dir / "cut.pcd");
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.error().message.find("truncated"), std::string::npos) << cut.error().message;

  EXPECT_FALSE(write_pcd(dir / "empty.pcd", PointCloud{}).ok());
  EXPECT_FALSE(fs::exists(dir / "empty.pcd"));
  fs::remove_all(dir);
}

TEST(FileIo, AtomicWriteReplacesWholeFile) {
  const fs::path dir = temp_dir("atomic");
  ASSERT_TRUE(write_file_atomically(dir / "a.txt", "first version").ok());
  ASSERT_TRUE(write_file_atomically(dir / "a.txt", "second").ok());
  EXPECT_EQ(read_text_file(dir / "a.txt").value(), "second");
  auto failed = write_file_atomically(dir / "no-such-dir" / "a.txt", "x");
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(failed.error().message.find("no-such-dir"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Mesh, BoxAndCylinderAreas) {
  const TriangleMesh box = make_box({0, 0, 0}, {1, 2, 3}, 0);
  EXPECT_EQ(box.triangle_count(), 12u);
  EXPECT_NEAR(surface_area(box), 2 * (1 * 2 + 2 * 3 + 1 * 3), 1e-5);
  const TriangleMesh cyl = make_cylinder(0, 0, 1.0f, 0, 1.0f, 256, 0, false, false);
  EXPECT_NEAR(surface_area(cyl), 2 * M_PI, 1e-3);
  // Outward orientation: the box's bottom face normal points down.
  const auto& t = box.triangles[0];
  const Eigen::Vector3f n = (box.vertices[static_cast<std::size_t>(t[1])] - box.vertices[static_cast<std::size_t>(t[0])])
                                .cross(box.vertices[static_cast<std::size_t>(t[2])] - box.vertices[static_cast<std::size_t>(t[0])]);
  EXPECT_LT(n.z(), 0.0f);
}

}  // namespace
}  // namespace tlsbim

// PCD, PLY, PTX and XYZ (issue 11): files written by PCL (another writer) in every encoding,
// files written here byte by byte, and the malformed inputs that crashed the PCL-based PCD
// reader (each now one clear error).
#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/point_file.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("tlsbim-formats-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

pcl::PointCloud<pcl::PointXYZI> pcl_cloud(std::size_t n) {
  pcl::PointCloud<pcl::PointXYZI> c;
  for (std::size_t i = 0; i < n; ++i) {
    pcl::PointXYZI p;
    p.x = 0.01f * static_cast<float>(i);
    p.y = 2.0f - 0.003f * static_cast<float>(i);
    p.z = 1.25f;
    p.intensity = static_cast<float>(i % 100) / 100.0f;
    c.push_back(p);
  }
  return c;
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

std::vector<FileScan> scans_of(const fs::path& p, double scale = 1.0) {
  std::vector<FileScan> out;
  PointFileOptions o;
  o.scale_to_m = scale;
  const Status s = for_each_scan(p, o, [&](FileScan&& scan) -> Status {
    out.push_back(std::move(scan));
    return {};
  });
  EXPECT_TRUE(s.ok()) << s.error().message;
  return out;
}

std::string error_of(const fs::path& p) {
  const Status s = for_each_scan(p, {}, [](FileScan&&) -> Status { return {}; });
  return s ? "" : s.error().message;
}

// ---- PCD ----

TEST(Pcd, EveryEncodingWrittenByPclReadsTheSame) {
  const fs::path dir = temp_dir("pcl-pcd");
  const auto cloud = pcl_cloud(2500);
  pcl::PCDWriter writer;
  ASSERT_EQ(writer.writeASCII((dir / "ascii.pcd").string(), cloud), 0);
  ASSERT_EQ(writer.writeBinary((dir / "binary.pcd").string(), cloud), 0);
  ASSERT_EQ(writer.writeBinaryCompressed((dir / "compressed.pcd").string(), cloud), 0);
  pcl::PointCloud<pcl::PointXYZ> xyz;
  for (const auto& p : cloud) xyz.push_back({p.x, p.y, p.z});
  ASSERT_EQ(writer.writeBinaryCompressed((dir / "xyz.pcd").string(), xyz), 0);
  for (const char* name : {"ascii.pcd", "binary.pcd", "compressed.pcd", "xyz.pcd"}) {
    auto read = read_pcd_scan(dir / name);
    ASSERT_TRUE(read.ok()) << name << ": " << read.error().message;
    ASSERT_EQ(read->cloud.size(), cloud.size()) << name;
    for (std::size_t i = 0; i < cloud.size(); i += 97) {
      EXPECT_NEAR(read->cloud.points[i].x(), cloud[i].x, 1e-5) << name;
      EXPECT_NEAR(read->cloud.points[i].y(), cloud[i].y, 1e-5) << name;
      EXPECT_NEAR(read->cloud.intensity[i], std::string(name) == "xyz.pcd" ? 0.5f : cloud[i].intensity, 1e-5) << name;
    }
  }
}

TEST(Pcd, OursReadsBackAndPclReadsOurs) {
  const fs::path dir = temp_dir("ours-pcd");
  PointCloud c;
  for (int i = 0; i < 300; ++i) {
    c.push_back(Eigen::Vector3f(0.1f * static_cast<float>(i), 1.0f, -0.5f), 0.002f * static_cast<float>(i));
    c.normals.push_back(Eigen::Vector3f::UnitY());
  }
  ASSERT_TRUE(write_pcd(dir / "n.pcd", c).ok());
  auto back = read_pcd(dir / "n.pcd");
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->size(), c.size());
  EXPECT_TRUE(back->has_normals());
  EXPECT_EQ(back->points[123], c.points[123]);
  pcl::PointCloud<pcl::PointXYZINormal> theirs;
  ASSERT_EQ(pcl::io::loadPCDFile((dir / "n.pcd").string(), theirs), 0);
  ASSERT_EQ(theirs.size(), c.size());
  EXPECT_FLOAT_EQ(theirs[123].x, c.points[123].x());
  EXPECT_FLOAT_EQ(theirs[123].normal_y, 1.0f);
  auto count = pcd_point_count(dir / "n.pcd");
  ASSERT_TRUE(count.ok());
  EXPECT_EQ(*count, 300u);
}

TEST(Pcd, ViewpointIsTheScansPoseAndNanRowsAreCounted) {
  const fs::path dir = temp_dir("viewpoint");
  write_text(dir / "v.pcd",
             "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 1 2 3 0.7071068 0 0 0.7071068\nPOINTS 3\nDATA ascii\n"
             "1 0 0\nnan nan nan\n0 2 0\n");
  const auto scans = scans_of(dir / "v.pcd");
  ASSERT_EQ(scans.size(), 1u);
  EXPECT_EQ(scans[0].records, 3u);
  EXPECT_EQ(scans[0].non_finite, 1u);
  EXPECT_EQ(scans[0].cloud_scan.size(), 2u);
  ASSERT_TRUE(scans[0].T_world_scan.has_value());
  EXPECT_NEAR(scans[0].T_world_scan->translation().y(), 2.0, 1e-9);
  EXPECT_NEAR(yaw_of(*scans[0].T_world_scan), M_PI / 2, 1e-6);
}

// The inputs that crashed PCL's reader behind ours (issue 11), each now one line.
struct BadPcd {
  const char* name;
  std::string bytes;
  const char* says;
};

std::vector<BadPcd> bad_pcds() {
  const std::string head = "VERSION 0.7\nFIELDS x y z\n";
  std::string compressed = head + "SIZE 4 4 4\nTYPE F F F\nWIDTH 10\nHEIGHT 1\nPOINTS 10\nDATA binary_compressed\n";
  const std::uint32_t sizes[2] = {4, 12};  // uncompresses to 12 bytes, 10 points need 120
  compressed.append(reinterpret_cast<const char*>(sizes), 8);
  compressed.append("\x01\x02\x03\x04", 4);
  return {
      {"unknown_first_key", "FOO bar\n" + head + "SIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n", "not a PCD header key"},
      {"negative_count", head + "SIZE 4 4 4\nTYPE F F F\nCOUNT -1 1 1\nWIDTH 1\nPOINTS 1\nDATA binary\n", "is not a count"},
      {"compressed_too_small", compressed, "uncompresses to 12 bytes"},
      {"partial_size", head + "SIZE 4x 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA binary\n", "is not a count"},
      {"zero_points", head + "SIZE 4 4 4\nTYPE F F F\nWIDTH 0\nPOINTS 0\nDATA binary\n", "no points"},
      {"truncated_binary", head + "SIZE 4 4 4\nTYPE F F F\nWIDTH 100\nPOINTS 100\nDATA binary\nabcd", "truncated"},
      {"truncated_ascii", head + "SIZE 4 4 4\nTYPE F F F\nWIDTH 3\nPOINTS 3\nDATA ascii\n1 2 3\n", "1 of the 3 points"},
      {"points_not_width_height", head + "SIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 2\nPOINTS 3\nDATA ascii\n", "not WIDTH x HEIGHT"},
      {"no_xyz", "VERSION 0.7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n", "no x, y and z"},
      {"bad_lzf", head + "SIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA binary_compressed\n" + std::string("\x04\x00\x00\x00\x0c\x00\x00\x00\xff\xff\xff\xff", 12),
       "corrupt"},
      {"huge_width", head + "SIZE 4 4 4\nTYPE F F F\nWIDTH 99999999999999\nPOINTS 1\nDATA binary\n", "exceeds"},
      {"raw_bytes_header", std::string("\x89\x01\x02\xff garbage\n", 14), "not a PCD header key"},
  };
}

class PcdMalformed : public ::testing::TestWithParam<BadPcd> {};

TEST_P(PcdMalformed, IsOneClearErrorNamingTheFile) {
  const fs::path dir = temp_dir(GetParam().name);
  const fs::path file = dir / (std::string(GetParam().name) + ".pcd");
  write_text(file, GetParam().bytes);
  auto read = read_pcd(file);
  ASSERT_FALSE(read.ok());
  const std::string& e = read.error().message;
  EXPECT_NE(e.find(file.string()), std::string::npos) << e;
  EXPECT_NE(e.find(GetParam().says), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  for (char c : e) EXPECT_TRUE(std::isprint(static_cast<unsigned char>(c))) << e;
}

INSTANTIATE_TEST_SUITE_P(Inputs, PcdMalformed, ::testing::ValuesIn(bad_pcds()), [](const auto& param_info) { return std::string(param_info.param.name); });

// ---- PLY ----

TEST(Ply, AsciiAndBinaryWrittenByPclReadTheSame) {
  const fs::path dir = temp_dir("pcl-ply");
  const auto cloud = pcl_cloud(1500);
  pcl::PLYWriter writer;
  ASSERT_EQ(writer.write((dir / "ascii.ply").string(), cloud, false), 0);
  ASSERT_EQ(writer.write((dir / "binary.ply").string(), cloud, true), 0);
  for (const char* name : {"ascii.ply", "binary.ply"}) {
    const auto scans = scans_of(dir / name);
    ASSERT_EQ(scans.size(), 1u) << name;
    ASSERT_EQ(scans[0].cloud_scan.size(), cloud.size()) << name;
    for (std::size_t i = 0; i < cloud.size(); i += 101) {
      EXPECT_NEAR(scans[0].cloud_scan.points[i].x(), cloud[i].x, 1e-5) << name;
      EXPECT_NEAR(scans[0].cloud_scan.intensity[i], cloud[i].intensity, 1e-5) << name;
    }
  }
}

TEST(Ply, BigEndianDoublesColourAndFacesBeforeTheVertices) {
  const fs::path dir = temp_dir("ply-be");
  std::string b = "ply\r\nformat binary_big_endian 1.0\r\ncomment faces first\r\nelement face 2\r\nproperty list uchar int vertex_indices\r\n"
                  "element vertex 2\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\nproperty uchar red\r\nproperty uchar green\r\n"
                  "property uchar blue\r\nend_header\r\n";
  auto be = [&](const void* p, std::size_t n) {
    const auto* c = static_cast<const char*>(p);
    for (std::size_t i = 0; i < n; ++i) b += c[n - 1 - i];
  };
  for (int f = 0; f < 2; ++f) {
    b += '\x03';
    for (int i = 0; i < 3; ++i) be(&i, 4);
  }
  const double v[2][3] = {{1.5, -2.25, 3.0}, {0.125, 4.0, -1.0}};
  for (const auto& p : v) {
    for (double x : p) be(&x, 8);
    b += '\xff';
    b += '\x00';
    b += '\x00';
  }
  write_text(dir / "be.ply", b);
  const auto scans = scans_of(dir / "be.ply");
  ASSERT_EQ(scans.size(), 1u);
  ASSERT_EQ(scans[0].cloud_scan.size(), 2u);
  EXPECT_FLOAT_EQ(scans[0].cloud_scan.points[0].y(), -2.25f);
  EXPECT_FLOAT_EQ(scans[0].cloud_scan.points[1].x(), 0.125f);
  EXPECT_NEAR(scans[0].cloud_scan.intensity[0], 1.0 / 3.0, 1e-6);  // grey of pure red
}

TEST(Ply, WriteReadBackAndMalformedInputs) {
  const fs::path dir = temp_dir("ply-bad");
  PointCloud c;
  for (int i = 0; i < 50; ++i) c.push_back(Eigen::Vector3f(static_cast<float>(i), 0, 1), 0.5f);
  ASSERT_TRUE(write_ply(dir / "ours.ply", c).ok());
  EXPECT_EQ(scans_of(dir / "ours.ply").at(0).cloud_scan.size(), 50u);
  write_text(dir / "prop.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n1\n");
  EXPECT_NE(error_of(dir / "prop.ply").find("cannot read property 'property float128 x'"), std::string::npos) << error_of(dir / "prop.ply");
  write_text(dir / "short.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\nproperty float y\nproperty float z\nend_header\nabc");
  EXPECT_NE(error_of(dir / "short.ply").find("truncated"), std::string::npos);
  write_text(dir / "empty.ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
  EXPECT_NE(error_of(dir / "empty.ply").find("no points"), std::string::npos);
  write_text(dir / "noend.ply", "ply\nformat ascii 1.0\nelement vertex 1\n");
  EXPECT_NE(error_of(dir / "noend.ply").find("without end_header"), std::string::npos);
  write_text(dir / "magic.ply", "PLY?\nformat ascii 1.0\n");
  EXPECT_NE(error_of(dir / "magic.ply").find("not a PLY file"), std::string::npos) << error_of(dir / "magic.ply");
  write_text(dir / "empty_file.ply", "");
  EXPECT_NE(error_of(dir / "empty_file.ply").find("not a PLY file"), std::string::npos);
  // Found by fuzz_read_ply: an element before the vertices with two billion records of nothing (or
  // more records than the file has bytes) looped for ever instead of failing.
  const std::string vertices = "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  write_text(dir / "many.ply", "ply\nformat binary_little_endian 1.0\nelement skip 2000000000\nproperty uchar a\n" + vertices + "123456789012");
  EXPECT_NE(error_of(dir / "many.ply").find("promises 2000000000 records of element skip"), std::string::npos) << error_of(dir / "many.ply");
  write_text(dir / "nothing.ply", "ply\nformat binary_little_endian 1.0\nelement skip 2000000000\n" + vertices + std::string(12, '\0'));
  EXPECT_EQ(scans_of(dir / "nothing.ply").at(0).cloud_scan.size(), 1u);
}

// Files made by other programs a surveyor has: Open3D (Debian's python3-open3d) writing PLY
// and PCD in every encoding, and PCL's command-line converter pcl_pcd2ply. The test fails
// when they are missing (scripts/setup.sh installs them).
TEST(OtherWriters, Open3dAndPclToolsFilesReadTheSame) {
  const fs::path dir = temp_dir("other-writers");
  PointCloud ours;
  std::ofstream text(dir / "points.txt");
  for (int i = 0; i < 777; ++i) {
    const Eigen::Vector3f p(0.013f * static_cast<float>(i), 3.0f - 0.007f * static_cast<float>(i), 0.25f * static_cast<float>(i % 9));
    const float grey = static_cast<float>(i % 256) / 255.0f;
    ours.push_back(p, grey);
    text << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << grey << '\n';
  }
  text.close();
  const std::string open3d = "/usr/bin/python3 " + std::string(TLSBIM_TEST_TOOLS) + "/open3d_write.py " + (dir / "points.txt").string() + " " +
                             dir.string() + " > " + (dir / "o3d.log").string() + " 2>&1";
  ASSERT_EQ(std::system(open3d.c_str()), 0) << "Open3D (python3-open3d) is missing or failed: run scripts/setup.sh";
  ASSERT_TRUE(write_pcd(dir / "ours.pcd", ours).ok());
  for (const char* format : {"0", "1"}) {
    const std::string convert = std::string("pcl_pcd2ply -format ") + format + " " + (dir / "ours.pcd").string() + " " +
                                (dir / (std::string("pcl_tools_") + format + ".ply")).string() + " > /dev/null 2>&1";
    ASSERT_EQ(std::system(convert.c_str()), 0) << "pcl_pcd2ply (pcl-tools) is missing or failed: run scripts/setup.sh";
  }
  for (const char* name : {"o3d_ascii.ply", "o3d_binary.ply", "o3d_ascii.pcd", "o3d_binary.pcd", "o3d_compressed.pcd", "pcl_tools_0.ply", "pcl_tools_1.ply"}) {
    const auto scans = scans_of(dir / name);
    ASSERT_EQ(scans.size(), 1u) << name;
    ASSERT_EQ(scans[0].cloud_scan.size(), ours.size()) << name;
    double worst = 0.0, worst_grey = 0.0;
    for (std::size_t i = 0; i < ours.size(); ++i) {
      worst = std::max(worst, static_cast<double>((scans[0].cloud_scan.points[i] - ours.points[i]).cwiseAbs().maxCoeff()));
      worst_grey = std::max(worst_grey, std::abs(static_cast<double>(scans[0].cloud_scan.intensity[i] - ours.intensity[i])));
    }
    EXPECT_LE(worst, 1e-5) << name;
    EXPECT_LE(worst_grey, 1.0 / 255.0 + 1e-6) << name;  // colour is 8-bit in some of them
  }
}

// ---- PTX ----

TEST(Ptx, TwoScansWithTheirRegistrationMatricesAndMissingReturns) {
  const fs::path dir = temp_dir("ptx");
  // Scan 0: identity; scan 1: turned 90 deg about z and moved to (10, 0, 0). Row vectors:
  // p_world = [p 1] M, so M's rows are the images of the axes, then the translation.
  const std::string scan0 = "2\n2\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n1 0 0 0.5\n0 0 0 0.5\n0 2 0 0.25\n0 0 3 1\n";
  const std::string scan1 = "1\n3\n10 0 0\n0 1 0\n-1 0 0\n0 0 1\n0 1 0 0\n-1 0 0 0\n0 0 1 0\n10 0 0 1\n1 0 0 0.5 255 0 0\n0 1 0 0.5 0 255 0\n0 0 0 0 0 0 0\n";
  write_text(dir / "two.ptx", scan0 + scan1);
  const auto scans = scans_of(dir / "two.ptx");
  ASSERT_EQ(scans.size(), 2u);
  EXPECT_EQ(scans[0].records, 4u);
  EXPECT_EQ(scans[0].invalid, 1u);
  EXPECT_EQ(scans[0].cloud_scan.size(), 3u);
  EXPECT_EQ(scans[1].invalid, 1u);
  ASSERT_TRUE(scans[1].T_world_scan.has_value());
  const Eigen::Vector3d p = *scans[1].T_world_scan * Eigen::Vector3d(1, 0, 0);  // x of the scanner points along world y
  EXPECT_NEAR(p.x(), 10.0, 1e-12);
  EXPECT_NEAR(p.y(), 1.0, 1e-12);
}

TEST(Ptx, ANonRigidMatrixATruncatedScanAndUnitsInMillimetres) {
  const fs::path dir = temp_dir("ptx-bad");
  write_text(dir / "shear.ptx", "1\n1\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0.5 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n1 2 3 0.5\n");
  EXPECT_NE(error_of(dir / "shear.ptx").find("not a rigid transform"), std::string::npos) << error_of(dir / "shear.ptx");
  write_text(dir / "short.ptx", "10\n10\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n1 2 3 0.5\n");
  EXPECT_NE(error_of(dir / "short.ptx").find("truncated"), std::string::npos) << error_of(dir / "short.ptx");
  write_text(dir / "zero.ptx", "0\n0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_NE(error_of(dir / "zero.ptx").find("holds no points"), std::string::npos) << error_of(dir / "zero.ptx");
  write_text(dir / "magic.ptx", "PTX file\n");
  EXPECT_NE(error_of(dir / "magic.ptx").find("not a PTX file"), std::string::npos) << error_of(dir / "magic.ptx");
  write_text(dir / "mm.ptx", "1\n1\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n1000 2000 0 1\n1000 2000 3000 0.5\n");
  const auto scans = scans_of(dir / "mm.ptx", 0.001);
  ASSERT_EQ(scans.size(), 1u);
  EXPECT_NEAR(scans[0].cloud_scan.points[0].z(), 3.0, 1e-6);
  EXPECT_NEAR(scans[0].T_world_scan->translation().y(), 2.0, 1e-12);
}

// ---- XYZ ----

TEST(Xyz, ColumnsWithAHeaderCommasAndComments) {
  const fs::path dir = temp_dir("xyz");
  write_text(dir / "a.txt", "# exported\nX,Y,Z,Intensity\n1,2,3,100\n4,5,6,200\nnan,1,1,5\n");
  const auto scans = scans_of(dir / "a.txt");
  ASSERT_EQ(scans.size(), 1u);
  EXPECT_EQ(scans[0].records, 3u);
  EXPECT_EQ(scans[0].non_finite, 1u);
  ASSERT_EQ(scans[0].cloud_scan.size(), 2u);
  EXPECT_NEAR(scans[0].cloud_scan.intensity[1], 1.0, 1e-6);  // by the maximum, 200
  write_text(dir / "bad.xyz", "1 2 3\n4 5\n");
  EXPECT_NE(error_of(dir / "bad.xyz").find("line 2: 2 columns"), std::string::npos) << error_of(dir / "bad.xyz");
  write_text(dir / "empty.xyz", "# nothing\n\n");
  EXPECT_NE(error_of(dir / "empty.xyz").find("no rows of points"), std::string::npos);
  write_text(dir / "what.dat", "1 2 3\n");
  EXPECT_NE(error_of(dir / "what.dat").find("unknown scan format"), std::string::npos);
}

}  // namespace
}  // namespace tlsbim

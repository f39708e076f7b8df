// E57 (issue 11): our writer and reader against each other and against an independent
// reader, web-e57 (the e57 Rust crate as WebAssembly, from the npm registry, run under node);
// damaged files (a bad CRC page, truncation, a broken XML section, a non-rigid pose) give one
// clear error naming the file and where.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tlsbim/common/e57_io.hpp"
#include "tlsbim/common/point_file.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("tlsbim-e57-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A scan-like cloud: points on a sphere of radius 2-6 m with intensity in [0, 1].
PointCloud sample_cloud(std::size_t n, double offset) {
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i);
    const double az = 0.013 * t, el = -1.0 + 2.0 * std::fmod(0.0071 * t, 1.0);
    const double r = 2.0 + 4.0 * std::fmod(0.37 * t + offset, 1.0);
    c.push_back(Eigen::Vector3d(r * std::cos(el) * std::cos(az), r * std::cos(el) * std::sin(az), r * std::sin(el)).cast<float>(),
                static_cast<float>(std::fmod(0.011 * t, 1.0)));
  }
  return c;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

// Recomputes the CRC of every page, as a writer of the edited file would.
void fix_crcs(std::string& bytes) {
  for (std::size_t page = 0; page + 1024 <= bytes.size(); page += 1024) {
    const std::uint32_t c = crc32c(reinterpret_cast<const std::uint8_t*>(bytes.data() + page), 1020);
    for (int i = 0; i < 4; ++i) bytes[page + 1020 + static_cast<std::size_t>(i)] = static_cast<char>(c >> (24 - 8 * i));
  }
}

struct Variant {
  const char* name;
  E57WriteOptions options;
  double tolerance_m;  // the file's precision
};

std::vector<Variant> variants() {
  E57WriteOptions scaled;
  scaled.coordinates = E57Coordinates::cartesian_scaled;
  scaled.resolution_m = 1e-4;
  E57WriteOptions spherical;
  spherical.coordinates = E57Coordinates::spherical;
  E57WriteOptions colour_flags;
  colour_flags.colour = true;
  colour_flags.invalid_flags = true;
  E57WriteOptions scaled_colour_flags = scaled;
  scaled_colour_flags.colour = true;
  scaled_colour_flags.invalid_flags = true;
  return {{"cartesian_float", {}, 1e-6},
          {"cartesian_scaled", scaled, 0.5e-4 + 1e-6},
          {"spherical", spherical, 1e-5},
          {"colour_and_invalid_flags", colour_flags, 1e-6},
          {"scaled_colour_and_invalid_flags", scaled_colour_flags, 0.5e-4 + 1e-6}};
}

class E57Variants : public ::testing::TestWithParam<Variant> {};

// Three scans with poses; every 17th point of the second flagged invalid where the variant
// writes flags. What we read back is what we wrote, to the file's precision.
TEST_P(E57Variants, ReadsBackWhatItWrote) {
  const Variant& v = GetParam();
  const fs::path dir = temp_dir(v.name);
  const std::vector<PointCloud> clouds = {sample_cloud(5000, 0.0), sample_cloud(20011, 0.3), sample_cloud(77, 0.6)};
  std::vector<char> invalid(clouds[1].size(), 0);
  for (std::size_t i = 0; i < invalid.size(); i += 17) invalid[i] = 1;
  std::vector<Pose> poses = {Pose::Identity(), pose_from_xyz_yaw(5.0, -2.0, 0.1, 0.7), pose_from_xyz_yaw(-3.0, 8.0, 0.0, -2.0)};
  std::vector<E57WriteScan> scans;
  for (std::size_t k = 0; k < clouds.size(); ++k) scans.push_back({"station " + std::to_string(k), &clouds[k], poses[k], k == 1 ? &invalid : nullptr});
  const fs::path file = dir / "scans.e57";
  ASSERT_TRUE(write_e57(file, scans, v.options).ok());
  EXPECT_EQ(fs::file_size(file) % 1024, 0u);

  auto reader = E57Reader::open(file);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  ASSERT_EQ(reader->scans().size(), 3u);
  for (std::size_t k = 0; k < clouds.size(); ++k) {
    const E57ScanInfo& info = reader->scans()[k];
    EXPECT_EQ(info.name, "station " + std::to_string(k));
    EXPECT_EQ(info.records, clouds[k].size());
    ASSERT_TRUE(info.T_world_scan.has_value());
    EXPECT_LT((info.T_world_scan->matrix() - poses[k].matrix()).cwiseAbs().maxCoeff(), 1e-12);
    E57ScanCounts counts;
    auto cloud = reader->read_scan(k, {}, &counts);
    ASSERT_TRUE(cloud.ok()) << cloud.error().message;
    const bool flagged = k == 1 && v.options.invalid_flags;
    const std::size_t expected_invalid = flagged ? (invalid.size() + 16) / 17 : 0;
    EXPECT_EQ(counts.records, clouds[k].size());
    EXPECT_EQ(counts.invalid, expected_invalid);
    ASSERT_EQ(cloud->size(), clouds[k].size() - expected_invalid);
    double worst = 0.0, worst_intensity = 0.0;
    for (std::size_t i = 0, j = 0; i < clouds[k].size(); ++i) {
      if (flagged && invalid[i] != 0) continue;
      worst = std::max(worst, static_cast<double>((cloud->points[j] - clouds[k].points[i]).cwiseAbs().maxCoeff()));
      worst_intensity = std::max(worst_intensity, std::abs(static_cast<double>(cloud->intensity[j] - clouds[k].intensity[i])));
      ++j;
    }
    EXPECT_LE(worst, v.tolerance_m) << "scan " << k;
    EXPECT_LE(worst_intensity, 1e-6) << "scan " << k;
  }
}

// web-e57 reads what we write: the same number of valid points, and the same coordinates
// (it applies each scan's pose) to the file's precision.
TEST_P(E57Variants, WebE57ReadsTheSamePoints) {
  const Variant& v = GetParam();
  const fs::path dir = temp_dir(std::string("web-") + v.name);
  const std::vector<PointCloud> clouds = {sample_cloud(3000, 0.1), sample_cloud(1001, 0.2)};
  std::vector<char> invalid(clouds[0].size(), 0);
  for (std::size_t i = 0; i < invalid.size(); i += 9) invalid[i] = 1;
  const std::vector<Pose> poses = {pose_from_xyz_yaw(1.0, 2.0, 0.3, 0.4), pose_from_xyz_yaw(-4.0, 0.5, 0.0, 2.5)};
  std::vector<E57WriteScan> scans = {{"a", &clouds[0], poses[0], &invalid}, {"b", &clouds[1], poses[1], nullptr}};
  const fs::path file = dir / "web.e57";
  ASSERT_TRUE(write_e57(file, scans, v.options).ok());

  ASSERT_EQ(std::system((std::string(TLSBIM_NODE) + " --version > /dev/null 2>&1").c_str()), 0) << "node (" << TLSBIM_NODE << ") is missing: run scripts/setup.sh";
  ASSERT_TRUE(fs::exists(fs::path(TLSBIM_WEB_E57) / "e57.js")) << "web-e57 is missing at " << TLSBIM_WEB_E57 << ": run scripts/setup.sh";
  const fs::path xyz = dir / "web.xyz";
  const std::string command = std::string(TLSBIM_NODE) + " --no-warnings --experimental-wasm-modules " + TLSBIM_TEST_TOOLS + "/web_e57_xyz.mjs " +
                              TLSBIM_WEB_E57 + " " + file.string() + " > " + xyz.string() + " 2> " + (dir / "web.err").string();
  ASSERT_EQ(std::system(command.c_str()), 0) << read_bytes(dir / "web.err");
  std::ifstream in(xyz);
  std::vector<Eigen::Vector3d> theirs;
  for (std::string line; std::getline(in, line);) {
    std::istringstream s(line);
    Eigen::Vector3d p;
    s >> p.x() >> p.y() >> p.z();
    if (s) theirs.push_back(p);
  }
  std::vector<Eigen::Vector3d> ours;
  for (std::size_t k = 0; k < clouds.size(); ++k) {
    for (std::size_t i = 0; i < clouds[k].size(); ++i) {
      if (k == 0 && v.options.invalid_flags && invalid[i] != 0) continue;
      ours.push_back(poses[k] * clouds[k].points[i].cast<double>());
    }
  }
  ASSERT_EQ(theirs.size(), ours.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < ours.size(); ++i) worst = std::max(worst, (theirs[i] - ours[i]).norm());
  EXPECT_LE(worst, 2.0 * v.tolerance_m);
}

INSTANTIATE_TEST_SUITE_P(Writers, E57Variants, ::testing::ValuesIn(variants()), [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(Crc32c, KnownVectors) {
  const std::string check = "123456789";
  EXPECT_EQ(crc32c(reinterpret_cast<const std::uint8_t*>(check.data()), check.size()), 0xE3069283u);  // the CRC-32C check value
  EXPECT_EQ(crc32c(nullptr, 0), 0u);
  const std::vector<std::uint8_t> zeros(32, 0);
  EXPECT_EQ(crc32c(zeros.data(), zeros.size()), 0x8A9136AAu);  // RFC 3720, B.4
}

class E57Damage : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir("damage");
    cloud_ = sample_cloud(4000, 0.5);
    good_ = dir_ / "good.e57";
    ASSERT_TRUE(write_e57(good_, {{"only", &cloud_, pose_from_xyz_yaw(1, 2, 3, 0.5), nullptr}}).ok());
    bytes_ = read_bytes(good_);
  }
  // The error of opening and reading `bytes` as a file.
  std::string error_of(const std::string& bytes, const std::string& name) {
    const fs::path p = dir_ / name;
    write_bytes(p, bytes);
    auto reader = E57Reader::open(p);
    if (!reader) return reader.error().message;
    for (std::size_t k = 0; k < reader->scans().size(); ++k) {
      auto c = reader->read_scan(k);
      if (!c) return c.error().message;
    }
    return "";
  }
  std::size_t xml_at(const std::string& what) const { return bytes_.find(what); }

  fs::path dir_, good_;
  PointCloud cloud_;
  std::string bytes_;
};

TEST_F(E57Damage, ABadCrcNamesThePage) {
  std::string b = bytes_;
  b[3 * 1024 + 100] = static_cast<char>(b[3 * 1024 + 100] ^ 0x5A);
  const std::string e = error_of(b, "crc.e57");
  EXPECT_NE(e.find("page 3 "), std::string::npos) << e;
  EXPECT_NE(e.find("CRC-32C"), std::string::npos) << e;
  EXPECT_NE(e.find("crc.e57"), std::string::npos) << e;
}

TEST_F(E57Damage, TruncatedWrongMagicAndEmptyAreRefused) {
  const std::string truncated = error_of(bytes_.substr(0, bytes_.size() / 2 / 1024 * 1024), "short.e57");
  EXPECT_NE(truncated.find("truncated"), std::string::npos) << truncated;
  std::string magic = bytes_;
  magic[0] = 'X';
  EXPECT_NE(error_of(magic, "magic.e57").find("not an E57 file"), std::string::npos);
  EXPECT_NE(error_of("", "empty.e57").find("shorter than one E57 page"), std::string::npos);
  const std::string odd = error_of(bytes_.substr(0, bytes_.size() - 10), "odd.e57");
  EXPECT_FALSE(odd.empty());
}

TEST_F(E57Damage, AnXmlSectionThatIsNotWellFormedIsSaidSo) {
  std::string b = bytes_;
  const std::size_t at = xml_at("</data3D>");
  ASSERT_NE(at, std::string::npos);
  b.replace(at, 9, "</dataXX>");
  fix_crcs(b);
  const std::string e = error_of(b, "xml.e57");
  EXPECT_NE(e.find("not well formed"), std::string::npos) << e;
}

TEST_F(E57Damage, ANonRigidPoseIsRefused) {
  std::string b = bytes_;
  const std::size_t at = xml_at("<w type=\"Float\">");
  ASSERT_NE(at, std::string::npos);
  const std::size_t value = at + std::string("<w type=\"Float\">").size();
  b[value] = '3';  // |q| becomes about 3
  fix_crcs(b);
  const std::string e = error_of(b, "pose.e57");
  EXPECT_NE(e.find("not a rigid transform"), std::string::npos) << e;
  EXPECT_NE(e.find("data3D[0]/pose/rotation"), std::string::npos) << e;
}

TEST_F(E57Damage, AHeaderPromisingMoreRecordsThanTheSectionHoldsIsSaidSo) {
  std::string b = bytes_;
  const std::string count = "recordCount=\"4000\"";
  const std::size_t at = xml_at(count);
  ASSERT_NE(at, std::string::npos);
  b.replace(at, count.size(), "recordCount=\"4999\"");
  fix_crcs(b);
  const std::string e = error_of(b, "count.e57");
  EXPECT_NE(e.find("4000 of the 4999 records"), std::string::npos) << e;
}

TEST(E57Write, RefusesWhatItCannotWriteAndLeavesNothingBehind) {
  const fs::path dir = temp_dir("refuse");
  PointCloud bad = sample_cloud(10, 0.0);
  bad.points[3].x() = std::nanf("");
  EXPECT_FALSE(write_e57(dir / "a.e57", {{"nan", &bad, Pose::Identity(), nullptr}}).ok());
  EXPECT_FALSE(write_e57(dir / "b.e57", {}).ok());
  EXPECT_TRUE(fs::is_empty(dir));
}

}  // namespace
}  // namespace tlsbim

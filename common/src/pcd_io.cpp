#include "tlsbim/common/pcd_io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <fstream>
#include <map>
#include <sstream>

#include "tlsbim/common/pcl_conversion.hpp"

namespace tlsbim {
namespace {

bool has_field(const pcl::PCLPointCloud2& cloud, const char* name) {
  return std::any_of(cloud.fields.begin(), cloud.fields.end(), [&](const auto& f) { return f.name == name; });
}

Status fsync_and_rename(const std::filesystem::path& tmp, const std::filesystem::path& path) {
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return make_error(Errc::io_error, tmp.string() + ": cannot reopen for fsync");
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced) return make_error(Errc::io_error, tmp.string() + ": fsync failed");
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return make_error(Errc::io_error, path.string() + ": rename failed: " + ec.message());
  const int dir = ::open(path.parent_path().empty() ? "." : path.parent_path().c_str(), O_RDONLY | O_DIRECTORY);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
  return {};
}

struct PcdHeader {
  std::map<std::string, std::vector<std::string>> keys;
  std::size_t header_bytes = 0;  // where the data begins
  std::size_t points = 0;
};

// PCL's reader trusts the header and can crash on a malformed one, so the header is checked
// here first: every key present, field lists of one length, and enough data for binary files.
Result<PcdHeader> check_pcd_header(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(Errc::not_found, path.string() + ": cannot open");
  std::map<std::string, std::vector<std::string>> header;
  std::string line;
  std::size_t header_bytes = 0;
  while (header.count("DATA") == 0 && std::getline(in, line)) {
    header_bytes += line.size() + 1;
    if (header_bytes > 65536) break;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string key, value;
    words >> key;
    if (key.empty() || !std::all_of(key.begin(), key.end(), [](unsigned char c) { return std::isupper(c) || c == '_'; })) {
      return make_error(Errc::parse_error, path.string() + ": not a PCD file (bad header line '" + line.substr(0, 40) + "')");
    }
    auto& values = header[key];
    while (words >> value) values.push_back(value);
  }
  for (const char* key : {"FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "POINTS", "DATA"}) {
    if (header.count(key) == 0) return make_error(Errc::parse_error, path.string() + ": not a PCD file (no " + key + " in the header)");
  }
  const std::size_t fields = header["FIELDS"].size();
  if (fields == 0 || header["SIZE"].size() != fields || header["TYPE"].size() != fields ||
      (header.count("COUNT") && header["COUNT"].size() != fields)) {
    return make_error(Errc::parse_error, path.string() + ": PCD header FIELDS/SIZE/TYPE/COUNT lengths disagree");
  }
  std::size_t record = 0, width = 0, height = 0, points = 0;
  try {
    for (std::size_t i = 0; i < fields; ++i) {
      const std::size_t count = header.count("COUNT") ? std::stoul(header["COUNT"][i]) : 1;
      record += std::stoul(header["SIZE"][i]) * count;
    }
    width = std::stoul(header["WIDTH"].at(0));
    height = std::stoul(header["HEIGHT"].at(0));
    points = std::stoul(header["POINTS"].at(0));
  } catch (const std::exception&) {
    return make_error(Errc::parse_error, path.string() + ": PCD header has a non-numeric SIZE, COUNT, WIDTH, HEIGHT or POINTS");
  }
  if (points != width * height) return make_error(Errc::parse_error, path.string() + ": PCD header POINTS is not WIDTH x HEIGHT");
  const std::string data = header["DATA"].empty() ? "" : header["DATA"][0];
  if (data != "ascii" && data != "binary" && data != "binary_compressed") {
    return make_error(Errc::parse_error, path.string() + ": PCD DATA must be ascii, binary or binary_compressed");
  }
  if (data == "binary") {
    const auto size = std::filesystem::file_size(path);
    if (size < header_bytes + points * record) {
      return make_error(Errc::parse_error, path.string() + ": PCD file is truncated (" + std::to_string(size) + " bytes, header promises " +
                                               std::to_string(header_bytes + points * record) + ")");
    }
  }
  return PcdHeader{std::move(header), header_bytes, points};
}

// The layout write_pcd gives a cloud without normals: binary x y z intensity, four floats each.
bool is_binary_xyzi(const PcdHeader& h) {
  const auto is = [&](const char* key, std::vector<std::string> want) {
    const auto it = h.keys.find(key);
    return it != h.keys.end() && it->second == want;
  };
  const bool counts_one = h.keys.count("COUNT") == 0 || is("COUNT", {"1", "1", "1", "1"});
  return is("FIELDS", {"x", "y", "z", "intensity"}) && is("SIZE", {"4", "4", "4", "4"}) && is("TYPE", {"F", "F", "F", "F"}) &&
         counts_one && is("DATA", {"binary"});
}

// Reads that layout straight into the cloud's arrays: PCL's generic path (a blob, then a
// typed cloud, then ours) holds three copies of a storey's 30 M points and takes several
// seconds more.
Result<PointCloud> read_binary_xyzi(const std::filesystem::path& path, const PcdHeader& h) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(Errc::not_found, path.string() + ": cannot open");
  in.seekg(static_cast<std::streamoff>(h.header_bytes));
  PointCloud cloud;
  cloud.points.resize(h.points);
  cloud.intensity.resize(h.points);
  constexpr std::size_t kChunk = 1 << 16;
  std::vector<std::array<float, 4>> records(kChunk);
  for (std::size_t done = 0; done < h.points;) {
    const std::size_t n = std::min(kChunk, h.points - done);
    in.read(reinterpret_cast<char*>(records.data()), static_cast<std::streamsize>(n * sizeof(records[0])));
    if (!in) return make_error(Errc::parse_error, path.string() + ": PCD data ends early at point " + std::to_string(done));
    for (std::size_t i = 0; i < n; ++i) {
      cloud.points[done + i] = Eigen::Vector3f(records[i][0], records[i][1], records[i][2]);
      cloud.intensity[done + i] = records[i][3];
    }
    done += n;
  }
  return cloud;
}

// The header PCL writes for binary x y z intensity, then the records: one pass, no copy
// of the cloud (PCL's writer builds a typed cloud first, then maps the file).
bool write_binary_xyzi(const std::filesystem::path& path, const PointCloud& cloud) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return false;
  const std::size_t n = cloud.size();
  out << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
      << "WIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  constexpr std::size_t kChunk = 1 << 16;
  std::vector<std::array<float, 4>> records(std::min(kChunk, n));
  for (std::size_t done = 0; done < n;) {
    const std::size_t m = std::min(kChunk, n - done);
    for (std::size_t i = 0; i < m; ++i) {
      const Eigen::Vector3f& p = cloud.points[done + i];
      records[i] = {p.x(), p.y(), p.z(), cloud.intensity[done + i]};
    }
    out.write(reinterpret_cast<const char*>(records.data()), static_cast<std::streamsize>(m * sizeof(records[0])));
    done += m;
  }
  out.flush();
  return static_cast<bool>(out);
}

}  // namespace

Status write_pcd(const std::filesystem::path& path, const PointCloud& cloud) {
  if (!is_consistent(cloud)) return make_error(Errc::invalid_argument, path.string() + ": point cloud arrays have inconsistent lengths");
  if (cloud.empty()) return make_error(Errc::invalid_argument, path.string() + ": refusing to write an empty point cloud");
  const std::filesystem::path tmp = path.string() + ".tmp." + std::to_string(::getpid());
  int rc = 0;
  if (cloud.has_normals()) {
    rc = pcl::io::savePCDFileBinary(tmp.string(), *to_pcl_xyzi_normal(cloud));
  } else {
    rc = write_binary_xyzi(tmp, cloud) ? 0 : -1;
  }
  if (rc != 0) {
    std::filesystem::remove(tmp);
    return make_error(Errc::io_error, path.string() + ": PCL could not write the PCD file");
  }
  return fsync_and_rename(tmp, path);
}

Result<PointCloud> read_pcd(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) return make_error(Errc::not_found, path.string() + ": no such file");
  auto header = check_pcd_header(path);
  if (!header) return std::move(header).error();
  if (is_binary_xyzi(*header)) return read_binary_xyzi(path, *header);
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  if (reader.read(path.string(), blob) != 0) return make_error(Errc::parse_error, path.string() + ": not a readable PCD file");
  if (!has_field(blob, "x") || !has_field(blob, "y") || !has_field(blob, "z")) {
    return make_error(Errc::invalid_data, path.string() + ": PCD has no x, y, z fields");
  }
  const bool with_intensity = has_field(blob, "intensity");
  const bool with_normals = has_field(blob, "normal_x") && has_field(blob, "normal_y") && has_field(blob, "normal_z");
  if (with_normals) {
    pcl::PointCloud<pcl::PointXYZINormal> cloud;
    pcl::fromPCLPointCloud2(blob, cloud);
    return from_pcl(cloud);
  }
  if (with_intensity) {
    pcl::PointCloud<pcl::PointXYZI> cloud;
    pcl::fromPCLPointCloud2(blob, cloud);
    return from_pcl(cloud);
  }
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromPCLPointCloud2(blob, cloud);
  return from_pcl(cloud);
}

}  // namespace tlsbim

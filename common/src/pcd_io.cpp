#include "tlsbim/common/pcd_io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>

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

}  // namespace

Status write_pcd(const std::filesystem::path& path, const PointCloud& cloud) {
  if (!is_consistent(cloud)) return make_error(Errc::invalid_argument, path.string() + ": point cloud arrays have inconsistent lengths");
  if (cloud.empty()) return make_error(Errc::invalid_argument, path.string() + ": refusing to write an empty point cloud");
  const std::filesystem::path tmp = path.string() + ".tmp." + std::to_string(::getpid());
  int rc = 0;
  if (cloud.has_normals()) {
    rc = pcl::io::savePCDFileBinary(tmp.string(), *to_pcl_xyzi_normal(cloud));
  } else {
    rc = pcl::io::savePCDFileBinary(tmp.string(), *to_pcl_xyzi(cloud));
  }
  if (rc != 0) {
    std::filesystem::remove(tmp);
    return make_error(Errc::io_error, path.string() + ": PCL could not write the PCD file");
  }
  return fsync_and_rename(tmp, path);
}

Result<PointCloud> read_pcd(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) return make_error(Errc::not_found, path.string() + ": no such file");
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

#include "tlsbim/common/pcl_conversion.hpp"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace tlsbim {
namespace {

template <class PclCloud>
void set_unorganised(PclCloud& out, std::size_t n) {
  out.points.resize(n);
  out.width = static_cast<std::uint32_t>(n);
  out.height = 1;
  out.is_dense = true;
}

}  // namespace

std::shared_ptr<PclXyz> to_pcl_xyz(const PointCloud& cloud) {
  auto out = std::make_shared<PclXyz>();
  set_unorganised(*out, cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) out->points[i].getVector3fMap() = cloud.points[i];
  return out;
}

std::shared_ptr<PclXyzi> to_pcl_xyzi(const PointCloud& cloud) {
  auto out = std::make_shared<PclXyzi>();
  set_unorganised(*out, cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    out->points[i].getVector3fMap() = cloud.points[i];
    out->points[i].intensity = cloud.intensity[i];
  }
  return out;
}

std::shared_ptr<PclXyziNormal> to_pcl_xyzi_normal(const PointCloud& cloud) {
  auto out = std::make_shared<PclXyziNormal>();
  set_unorganised(*out, cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    auto& p = out->points[i];
    p.getVector3fMap() = cloud.points[i];
    p.intensity = cloud.intensity[i];
    if (cloud.has_normals()) {
      p.getNormalVector3fMap() = cloud.normals[i];
    } else {
      p.normal_x = p.normal_y = p.normal_z = std::numeric_limits<float>::quiet_NaN();
    }
  }
  return out;
}

PointCloud from_pcl(const PclXyz& cloud) {
  PointCloud out;
  out.reserve(cloud.size());
  for (const auto& p : cloud.points) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) out.push_back(p.getVector3fMap(), 0.0f);
  }
  return out;
}

PointCloud from_pcl(const PclXyzi& cloud) {
  PointCloud out;
  out.reserve(cloud.size());
  for (const auto& p : cloud.points) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) out.push_back(p.getVector3fMap(), p.intensity);
  }
  return out;
}

PointCloud from_pcl(const PclXyziNormal& cloud) {
  PointCloud out;
  out.reserve(cloud.size());
  bool all_normals = true;
  for (const auto& p : cloud.points) {
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) continue;
    out.push_back(p.getVector3fMap(), p.intensity);
    out.normals.push_back(p.getNormalVector3fMap());
    all_normals = all_normals && std::isfinite(p.normal_x) && std::isfinite(p.normal_y) && std::isfinite(p.normal_z);
  }
  if (!all_normals) out.normals.clear();
  return out;
}

}  // namespace tlsbim

#include "tlsbim/common/point_cloud.hpp"

namespace tlsbim {

void PointCloud::append(const PointCloud& other) {
  const bool keep_normals = (empty() || has_normals()) && other.has_normals();
  points.insert(points.end(), other.points.begin(), other.points.end());
  intensity.insert(intensity.end(), other.intensity.begin(), other.intensity.end());
  if (keep_normals) {
    normals.insert(normals.end(), other.normals.begin(), other.normals.end());
  } else {
    normals.clear();
  }
}

PointCloud transformed(const PointCloud& cloud_source, const Eigen::Isometry3d& T_target_source) {
  const Eigen::Isometry3f T = T_target_source.cast<float>();
  const Eigen::Matrix3f R = T.linear();
  PointCloud cloud_target;
  cloud_target.points.resize(cloud_source.size());
  for (std::size_t i = 0; i < cloud_source.size(); ++i) cloud_target.points[i] = T * cloud_source.points[i];
  cloud_target.intensity = cloud_source.intensity;
  if (cloud_source.has_normals()) {
    cloud_target.normals.resize(cloud_source.size());
    for (std::size_t i = 0; i < cloud_source.size(); ++i) cloud_target.normals[i] = R * cloud_source.normals[i];
  }
  return cloud_target;
}

bool is_consistent(const PointCloud& cloud) noexcept {
  return cloud.intensity.size() == cloud.points.size() &&
         (cloud.normals.empty() || cloud.normals.size() == cloud.points.size());
}

}  // namespace tlsbim

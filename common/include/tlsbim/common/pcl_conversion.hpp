// Conversion to and from pcl::PointCloud. PCL types are only forward-declared here so that a
// translation unit including this header does not pay for PCL's headers.
#pragma once

#include <memory>

#include "tlsbim/common/point_cloud.hpp"

namespace pcl {
struct PointXYZ;
struct PointXYZI;
struct PointNormal;
struct PointXYZINormal;
template <typename PointT>
class PointCloud;
}  // namespace pcl

namespace tlsbim {

using PclXyz = pcl::PointCloud<pcl::PointXYZ>;
using PclXyzi = pcl::PointCloud<pcl::PointXYZI>;
using PclXyziNormal = pcl::PointCloud<pcl::PointXYZINormal>;

std::shared_ptr<PclXyz> to_pcl_xyz(const PointCloud& cloud);
std::shared_ptr<PclXyzi> to_pcl_xyzi(const PointCloud& cloud);
std::shared_ptr<PclXyziNormal> to_pcl_xyzi_normal(const PointCloud& cloud);  // needs normals

PointCloud from_pcl(const PclXyz& cloud);
PointCloud from_pcl(const PclXyzi& cloud);
PointCloud from_pcl(const PclXyziNormal& cloud);

}  // namespace tlsbim

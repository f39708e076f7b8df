// The point cloud every stage shares: xyz + intensity, optional normals. Structure of
// arrays in Eigen/std types so that stages never need PCL in their interfaces.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <vector>

namespace tlsbim {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<float> intensity;        // one per point, in [0, 1]
  std::vector<Eigen::Vector3f> normals;  // empty, or one unit normal per point

  std::size_t size() const noexcept { return points.size(); }
  bool empty() const noexcept { return points.empty(); }
  bool has_normals() const noexcept { return !normals.empty(); }

  void reserve(std::size_t n) {
    points.reserve(n);
    intensity.reserve(n);
  }
  void push_back(const Eigen::Vector3f& p, float i) {
    points.push_back(p);
    intensity.push_back(i);
  }
  // Appends `other`; normals are kept only when both clouds carry them (or this one is empty).
  void append(const PointCloud& other);
};

// Returns T_target_source applied to every point (and normal) of cloud_source.
PointCloud transformed(const PointCloud& cloud_source, const Eigen::Isometry3d& T_target_source);

// True when every array has a consistent length.
bool is_consistent(const PointCloud& cloud) noexcept;

}  // namespace tlsbim

// A 3-D kd-tree over float points (nanoflann underneath, kept out of this header). It owns
// a copy of its points, so a tree can be moved around with the scan it indexes.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace tlsbim::reg {

class KdTree {
 public:
  KdTree();
  explicit KdTree(std::vector<Eigen::Vector3f> points);
  ~KdTree();
  KdTree(KdTree&&) noexcept;
  KdTree& operator=(KdTree&&) noexcept;
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  const std::vector<Eigen::Vector3f>& points() const noexcept;
  std::size_t size() const noexcept { return points().size(); }
  bool empty() const noexcept { return points().empty(); }

  // The nearest point closer than sqrt(max_distance_sq): true and its index and squared
  // distance, or false. The bound prunes the search, so small bounds make it fast.
  bool nearest(const Eigen::Vector3f& query, float max_distance_sq, std::uint32_t& index, float& distance_sq) const;

  // Up to k nearest points, closest first; returns how many were found.
  std::size_t knn(const Eigen::Vector3f& query, std::size_t k, std::uint32_t* indices, float* distances_sq) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tlsbim::reg

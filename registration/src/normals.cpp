#include "tlsbim/registration/normals.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <limits>

#include "parallel.hpp"

namespace tlsbim::reg {

std::vector<Eigen::Vector3f> estimate_normals(const KdTree& tree, const Eigen::Vector3f& viewpoint, const NormalConfig& config) {
  const auto& points = tree.points();
  std::vector<Eigen::Vector3f> normals(points.size(), Eigen::Vector3f::Zero());
  const std::size_t k = static_cast<std::size_t>(std::max(3, config.neighbours));
  const float max_d2 = config.max_radius > 0.0f ? config.max_radius * config.max_radius : std::numeric_limits<float>::max();
  detail::parallel_for(points.size(), config.threads, [&](std::size_t begin, std::size_t end, std::size_t) {
    std::vector<std::uint32_t> idx(k);
    std::vector<float> d2(k);
    for (std::size_t i = begin; i < end; ++i) {
      const std::size_t found = tree.knn(points[i], k, idx.data(), d2.data());
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      std::size_t n = 0;
      for (std::size_t j = 0; j < found; ++j) {
        if (d2[j] > max_d2) break;
        mean += points[idx[j]].cast<double>();
        ++n;
      }
      if (n < 5) continue;
      mean /= static_cast<double>(n);
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (std::size_t j = 0; j < n; ++j) {
        const Eigen::Vector3d d = points[idx[j]].cast<double>() - mean;
        cov.noalias() += d * d.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
      eig.computeDirect(cov);
      const Eigen::Vector3d lambda = eig.eigenvalues();  // ascending
      const double total = lambda.sum();
      if (!(total > 0.0) || lambda(0) / total > static_cast<double>(config.max_curvature)) continue;
      Eigen::Vector3f normal = eig.eigenvectors().col(0).cast<float>();
      if (normal.dot(viewpoint - points[i]) < 0.0f) normal = -normal;
      normals[i] = normal.normalized();
    }
  });
  return normals;
}

}  // namespace tlsbim::reg

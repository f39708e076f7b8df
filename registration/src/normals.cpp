#include "tlsbim/registration/normals.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "parallel.hpp"

namespace tlsbim::reg {

std::vector<Eigen::Vector3f> estimate_normals(const KdTree& tree, const Eigen::Vector3f& viewpoint, const NormalConfig& config) {
  const auto& points = tree.points();
  std::vector<Eigen::Vector3f> normals(points.size(), Eigen::Vector3f::Zero());
  const std::size_t k = static_cast<std::size_t>(std::max(3, config.neighbours));
  const float max_d2_fixed = config.max_radius > 0.0f ? config.max_radius * config.max_radius : std::numeric_limits<float>::max();
  const float min_cos_incidence = config.max_incidence_deg > 0.0f ? std::cos(config.max_incidence_deg * 0.017453292f) : 0.0f;
  const std::size_t k_wide = config.line_neighbours > 0 ? static_cast<std::size_t>(std::max(config.line_neighbours, config.neighbours)) : k;
  const bool grows = config.radius_spacings > 0.0f && config.angular_step_rad > 0.0f;
  detail::parallel_for(points.size(), config.threads, [&](std::size_t begin, std::size_t end, std::size_t) {
    std::vector<std::uint32_t> idx(std::max(k, k_wide));
    std::vector<float> d2(std::max(k, k_wide));
    for (std::size_t i = begin; i < end; ++i) {
      float max_d2 = max_d2_fixed;
      if (grows) {
        const float r = config.radius_spacings * config.angular_step_rad * (points[i] - viewpoint).norm();
        max_d2 = std::max(max_d2, r * r);
      }
      // The neighbourhood's covariance and its eigen-decomposition.
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
      const auto analyse = [&](std::size_t want, float reach2) -> std::size_t {
        const std::size_t found = tree.knn(points[i], want, idx.data(), d2.data());
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        std::size_t n = 0;
        for (std::size_t j = 0; j < found; ++j) {
          if (d2[j] > reach2) break;
          mean += points[idx[j]].cast<double>();
          ++n;
        }
        if (n < 5) return n;
        mean /= static_cast<double>(n);
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (std::size_t j = 0; j < n; ++j) {
          const Eigen::Vector3d d = points[idx[j]].cast<double>() - mean;
          cov.noalias() += d * d.transpose();
        }
        eig.computeDirect(cov);
        return n;
      };
      const auto line_like = [&] {
        const Eigen::Vector3d l = eig.eigenvalues();
        return l(1) < static_cast<double>(config.min_spread) * l(2);
      };
      if (analyse(k, max_d2) < 5) continue;
      // Sparse scans put a point's nearest neighbours on its own scan line (the rows of a far
      // or grazing surface lie farther apart than the columns): its plane is then undetermined
      // about that line, so a wider neighbourhood that reaches the next rows decides.
      const float wide2 = max_d2 * config.line_reach * config.line_reach;
      if (line_like() && k_wide > k && analyse(k_wide, std::min(wide2, std::numeric_limits<float>::max())) < 5) continue;
      if (line_like()) continue;
      const Eigen::Vector3d lambda = eig.eigenvalues();  // ascending
      const double total = lambda.sum();
      if (!(total > 0.0) || lambda(0) / total > static_cast<double>(config.max_curvature)) continue;
      Eigen::Vector3f normal = eig.eigenvectors().col(0).cast<float>().normalized();
      const Eigen::Vector3f to_view = viewpoint - points[i];
      if (normal.dot(to_view) < 0.0f) normal = -normal;
      if (min_cos_incidence > 0.0f && normal.dot(to_view) < min_cos_incidence * to_view.norm()) continue;
      normals[i] = normal;
    }
  });
  return normals;
}

}  // namespace tlsbim::reg

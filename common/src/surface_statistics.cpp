#include "tlsbim/common/surface_statistics.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <thread>

#include "tlsbim/common/parallel.hpp"

namespace tlsbim {
namespace {

struct KeyIndex {
  std::uint64_t key;
  std::uint32_t index;
  bool operator<(const KeyIndex& o) const { return key < o.key; }
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// The spread across the plane from the median absolute residual (1.4826 MAD is sigma for
// Gaussian noise): a patch at a depth edge holds a few mixed pixels behind its surface,
// which would inflate sqrt(lambda_min) however flat the rest is. The fitted plane takes 3
// of the n degrees of freedom.
double robust_sigma(const std::vector<Eigen::Vector3f>& points, const std::vector<KeyIndex>& items, std::size_t begin, std::size_t end,
                    const Eigen::Vector3d& centroid, const Eigen::Vector3d& normal, std::vector<double>& residuals) {
  residuals.clear();
  for (std::size_t k = begin; k < end; ++k) residuals.push_back(std::abs(normal.dot(points[items[k].index].cast<double>() - centroid)));
  const auto mid = residuals.begin() + static_cast<std::ptrdiff_t>(residuals.size() / 2);
  std::nth_element(residuals.begin(), mid, residuals.end());
  const double n = static_cast<double>(end - begin);
  return 1.4826 * *mid * std::sqrt(n / std::max(n - 3.0, 1.0));
}

}  // namespace

SurfaceStatistics measure_surfaces(const std::vector<Eigen::Vector3f>& points, const std::optional<Eigen::Vector3f>& viewpoint,
                                   const SurfaceStatisticsConfig& config, std::vector<SurfacePatch>* patches_out) {
  SurfaceStatistics out;
  if (patches_out != nullptr) patches_out->clear();
  const double h = config.patch_size;
  if (!(h > 0.0) || points.empty()) return out;
  std::size_t finite = 0;
  for (const auto& p : points) finite += p.allFinite() ? 1u : 0u;
  out.points = finite;
  if (finite == 0) return out;
  const std::size_t stride = std::max<std::size_t>(1, (finite + config.max_points - 1) / std::max<std::size_t>(config.max_points, 1));
  const double stride_correction = std::sqrt(static_cast<double>(stride));
  constexpr std::int64_t kOffset = std::int64_t{1} << 20;
  // What one grid of cubes measured.
  struct Grid {
    std::vector<double> sigmas, spacings, ranges, angles;
    std::vector<std::pair<double, double>> range_sigma;
    std::vector<SurfacePatch> patches;
  };
  // Two grids of cubes, the second shifted by half a cube. A plane lying in a cube face of
  // one grid (a wall at x = 0, a floor at a round height) is split there, each half keeping
  // one side of its noise: sigma reads sqrt(1 - 2/pi) = 0.60 of the truth and the spacing
  // sqrt(2) too wide. Such a cut patch (normal along an axis, centroid within 3 of its sigmas
  // of that axis' face) is left out; the other grid holds the plane whole mid-cube. The two
  // grids are measured side by side and their patches taken in grid order.
  const auto measure_grid = [&](double shift, Grid& g) {
    std::vector<KeyIndex> items;
    std::vector<double> residuals;
    items.reserve(finite / stride + 1);
    std::size_t seen = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3f& p = points[i];
      if (!p.allFinite() || (seen++ % stride) != 0) continue;
      std::uint64_t key = 0;
      bool inside = true;
      for (int a = 0; a < 3; ++a) {
        const std::int64_t c = static_cast<std::int64_t>(std::floor((static_cast<double>(p[a]) + shift) / h)) + kOffset;
        if (c < 0 || c >= 2 * kOffset) inside = false;
        key = (key << 21) | static_cast<std::uint64_t>(c & ((std::int64_t{1} << 21) - 1));
      }
      if (inside) items.push_back({key, static_cast<std::uint32_t>(i)});
    }
    std::sort(items.begin(), items.end());
    for (std::size_t b = 0; b < items.size();) {
      std::size_t e = b;
      while (e < items.size() && items[e].key == items[b].key) ++e;
      const std::size_t n = e - b;
      if (n >= config.min_points) {
        const Eigen::Vector3d origin = points[items[b].index].cast<double>();
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
        for (std::size_t k = b; k < e; ++k) {
          const Eigen::Vector3d q = points[items[k].index].cast<double>() - origin;
          sum += q;
          outer += q * q.transpose();
        }
        const Eigen::Vector3d mean = sum / static_cast<double>(n);
        const Eigen::Matrix3d cov = outer / static_cast<double>(n) - mean * mean.transpose();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
        eig.computeDirect(cov);
        const Eigen::Vector3d l = eig.eigenvalues().cwiseMax(0.0);  // ascending
        const Eigen::Vector3d centroid = origin + mean;
        Eigen::Vector3d normal = eig.eigenvectors().col(0);
        const bool planar = l(2) > 0.0 && l(0) <= config.max_flatness * l(1) && l(1) >= config.min_spread * l(2);
        // The residuals' median only for the planes (most cubes of a cluttered scan are not).
        const double sigma = planar ? robust_sigma(points, items, b, e, centroid, normal, residuals) : 0.0;
        int axis = 0;
        normal.cwiseAbs().maxCoeff(&axis);
        const double along = (centroid(axis) + shift) / h;
        const double to_face = h * std::abs(along - std::round(along));
        const bool cut = std::abs(normal(axis)) > 0.9 && to_face < 3.0 * sigma;
        if (planar && !cut) {
          SurfacePatch patch;
          double cos_incidence = 1.0;
          if (viewpoint) {
            const Eigen::Vector3d to_view = viewpoint->cast<double>() - centroid;
            const double range = to_view.norm();
            if (normal.dot(to_view) < 0.0) normal = -normal;
            cos_incidence = range > 1e-6 ? std::clamp(normal.dot(to_view) / range, 0.0, 1.0) : 1.0;
          }
          const double spacing = std::sqrt(12.0 * std::sqrt(l(1) * l(2)) / static_cast<double>(n)) / stride_correction;
          patch.centroid = centroid.cast<float>();
          patch.normal = normal.cast<float>();
          patch.sigma = static_cast<float>(sigma);
          patch.spacing = static_cast<float>(spacing);
          patch.points = static_cast<std::uint32_t>(n * stride);
          g.sigmas.push_back(sigma);
          g.spacings.push_back(spacing);
          if (viewpoint && cos_incidence > 0.3) {
            const double range = (centroid - viewpoint->cast<double>()).norm();
            g.ranges.push_back(range);
            g.range_sigma.emplace_back(range, sigma / cos_incidence);
            if (range > 1e-3) g.angles.push_back(spacing * std::sqrt(cos_incidence) / range);
          }
          if (patches_out != nullptr) g.patches.push_back(patch);
        }
      }
      b = e;
    }
  };
  Grid grids[2];
  if (resolve_threads(config.threads) > 1) {
    std::thread shifted([&] { measure_grid(0.5 * h, grids[1]); });
    measure_grid(0.0, grids[0]);
    shifted.join();
  } else {
    measure_grid(0.0, grids[0]);
    measure_grid(0.5 * h, grids[1]);
  }
  const auto joined = [&grids](auto member) {
    auto all = grids[0].*member;
    all.insert(all.end(), (grids[1].*member).begin(), (grids[1].*member).end());
    return all;
  };
  const std::vector<double> sigmas = joined(&Grid::sigmas), spacings = joined(&Grid::spacings), ranges = joined(&Grid::ranges),
                            angles = joined(&Grid::angles);
  std::vector<std::pair<double, double>> range_sigma = joined(&Grid::range_sigma);
  if (patches_out != nullptr) *patches_out = joined(&Grid::patches);
  out.planar_patches = sigmas.size();
  out.noise_m = median(sigmas);
  out.spacing_m = median(spacings);
  if (!spacings.empty()) {
    std::vector<double> v = spacings;
    const auto at = v.begin() + static_cast<std::ptrdiff_t>(0.9 * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), at, v.end());
    out.spacing_p90_m = *at;
  }
  if (viewpoint && !range_sigma.empty()) {
    out.median_range_m = median(ranges);
    out.angular_step_rad = median(angles);
    // sigma(r) = a + b r through the medians of the near and the far half of the patches
    // (robust to the few patches on edges and clutter whose sigma is not noise).
    std::sort(range_sigma.begin(), range_sigma.end());
    const std::size_t half = range_sigma.size() / 2;
    std::vector<double> r_near, s_near, r_far, s_far;
    for (std::size_t i = 0; i < range_sigma.size(); ++i) {
      (i < half ? r_near : r_far).push_back(range_sigma[i].first);
      (i < half ? s_near : s_far).push_back(range_sigma[i].second);
    }
    const double rn = median(r_near), sn = median(s_near), rf = median(r_far), sf = median(s_far);
    if (half >= 8 && rf - rn > 0.5) {
      out.noise_per_m = std::max(0.0, (sf - sn) / (rf - rn));
      out.noise_at_zero_m = std::max(0.0, std::min(sn, sf) > 0.0 ? sn - out.noise_per_m * rn : 0.0);
      if (out.noise_at_zero_m <= 0.0) out.noise_at_zero_m = std::min(sn, sf);
    } else {
      out.noise_at_zero_m = median(s_near.empty() ? s_far : s_near);
    }
  }
  return out;
}

}  // namespace tlsbim

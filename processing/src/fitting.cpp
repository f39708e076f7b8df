#include "tlsbim/processing/fitting.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "tlsbim/common/parallel.hpp"

namespace tlsbim::proc {
namespace {

// Width x height of the points' bounding box in a frame turned by `yaw`, between the 1st
// and 99th percentiles so that a few stray points (mixed pixels) do not widen it.
double bounding_area(const std::vector<Eigen::Vector2d>& points, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  std::vector<double> us, vs;
  us.reserve(points.size());
  vs.reserve(points.size());
  for (const auto& p : points) {
    us.push_back(c * p.x() + s * p.y());
    vs.push_back(-s * p.x() + c * p.y());
  }
  const auto span = [](std::vector<double>& v) {
    const auto lo = static_cast<std::ptrdiff_t>(0.01 * static_cast<double>(v.size() - 1));
    const auto hi = static_cast<std::ptrdiff_t>(0.99 * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + lo, v.end());
    const double a = v[static_cast<std::size_t>(lo)];
    std::nth_element(v.begin(), v.begin() + hi, v.end());
    return v[static_cast<std::size_t>(hi)] - a;
  };
  return span(us) * span(vs);
}

// The rectangle's sides at `yaw`: from the 1st and 99th percentiles, each side by least
// squares over the points near it.
RectangleFit fit_sides(const std::vector<Eigen::Vector2d>& points, double best) {
  RectangleFit fit;
  const double c = std::cos(best), s = std::sin(best);
  std::vector<Eigen::Vector2d> uv;
  uv.reserve(points.size());
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[2] = {-lo[0], -lo[1]};
  for (const auto& p : points) uv.emplace_back(c * p.x() + s * p.y(), -s * p.x() + c * p.y());
  for (int k = 0; k < 2; ++k) {
    std::vector<double> v;
    for (const auto& q : uv) v.push_back(q(k));
    std::sort(v.begin(), v.end());
    lo[k] = v[static_cast<std::size_t>(0.01 * static_cast<double>(v.size() - 1))];
    hi[k] = v[static_cast<std::size_t>(0.99 * static_cast<double>(v.size() - 1))];
  }
  // Each side by least squares over the points near it, away from the corners (where the
  // adjacent side's points and mixed pixels sit) and within 1.5 cm of the current estimate.
  for (int iteration = 0; iteration < 4; ++iteration) {
    double sum[4] = {0, 0, 0, 0};
    int count[4] = {0, 0, 0, 0};
    const double margin_u = 0.15 * (hi[0] - lo[0]), margin_v = 0.15 * (hi[1] - lo[1]);
    for (const auto& q : uv) {
      const bool inner_v = q.y() > lo[1] + margin_v && q.y() < hi[1] - margin_v;
      const bool inner_u = q.x() > lo[0] + margin_u && q.x() < hi[0] - margin_u;
      const double d[4] = {inner_v ? std::abs(q.x() - lo[0]) : 1e9, inner_v ? std::abs(q.x() - hi[0]) : 1e9,
                           inner_u ? std::abs(q.y() - lo[1]) : 1e9, inner_u ? std::abs(q.y() - hi[1]) : 1e9};
      const int side = static_cast<int>(std::min_element(d, d + 4) - d);
      if (d[side] > 0.015) continue;
      sum[side] += side < 2 ? q.x() : q.y();
      ++count[side];
    }
    if (count[0] >= 10) lo[0] = sum[0] / count[0];
    if (count[1] >= 10) hi[0] = sum[1] / count[1];
    if (count[2] >= 10) lo[1] = sum[2] / count[2];
    if (count[3] >= 10) hi[1] = sum[3] / count[3];
  }
  double sum2 = 0.0;
  for (const auto& q : uv) {
    const double d = std::min({std::abs(q.x() - lo[0]), std::abs(q.x() - hi[0]), std::abs(q.y() - lo[1]), std::abs(q.y() - hi[1])});
    sum2 += d * d;
  }
  const Eigen::Vector2d centre_uv(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]));
  fit.center = {c * centre_uv.x() - s * centre_uv.y(), s * centre_uv.x() + c * centre_uv.y()};
  fit.size = {hi[0] - lo[0], hi[1] - lo[1]};
  fit.yaw = best;
  fit.rms = std::sqrt(sum2 / static_cast<double>(points.size()));
  fit.ok = fit.size.minCoeff() > 0;
  return fit;
}

// The yaw (in [0, pi/2)) at which the points' projections on both axes pile up most: a box
// seen from one corner shows two faces, an L whose minimum-area rectangle is as small turned
// 45 degrees as aligned, while its faces seen edge-on make one sharp peak each.
double sharpest_projection_yaw(const std::vector<Eigen::Vector2d>& points) {
  constexpr double kBin = 0.01;
  constexpr int kYaws = 360;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  double reach = 0.0;
  for (const auto& p : points) reach = std::max(reach, (p - mean).norm());
  if (!std::isfinite(reach)) return 0.0;  // a non-finite point: the minimum-area yaw decides
  const auto bins = static_cast<std::size_t>(2.0 * reach / kBin) + 2;
  std::vector<int> u_bins(bins), v_bins(bins);
  const auto sharpness = [&](double yaw) {
    const double c = std::cos(yaw), s = std::sin(yaw);
    std::fill(u_bins.begin(), u_bins.end(), 0);
    std::fill(v_bins.begin(), v_bins.end(), 0);
    for (const auto& p : points) {
      const Eigen::Vector2d q = p - mean;
      ++u_bins[static_cast<std::size_t>((c * q.x() + s * q.y() + reach) / kBin)];
      ++v_bins[static_cast<std::size_t>((-s * q.x() + c * q.y() + reach) / kBin)];
    }
    double sum = 0.0;
    for (std::size_t b = 0; b < bins; ++b) sum += static_cast<double>(u_bins[b]) * u_bins[b] + static_cast<double>(v_bins[b]) * v_bins[b];
    return sum;
  };
  double best = 0.0, best_sharpness = -1.0;
  for (int i = 0; i < kYaws; ++i) {
    const double yaw = M_PI_2 * i / kYaws;
    const double v = sharpness(yaw);
    if (v > best_sharpness) {
      best_sharpness = v;
      best = yaw;
    }
  }
  return best;
}

}  // namespace

PlaneFit fit_plane(const std::vector<Eigen::Vector3d>& points) {
  PlaneFit fit;
  if (points.size() < 3) return fit;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d n = eig.eigenvectors().col(0);
  fit.plane << n, -n.dot(mean);
  fit.rms = std::sqrt(std::max(0.0, eig.eigenvalues()(0)) / static_cast<double>(points.size()));
  fit.ok = eig.eigenvalues()(1) > 1e-12;
  return fit;
}

CircleFit fit_circle_kasa(const std::vector<Eigen::Vector2d>& points) {
  CircleFit fit;
  if (points.size() < 3) return fit;
  // Centre the data for conditioning, solve [x y 1] [D E F]^T = -(x^2 + y^2).
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector2d q = p - mean;
    const Eigen::Vector3d a(q.x(), q.y(), 1.0);
    AtA += a * a.transpose();
    Atb += a * -(q.squaredNorm());
  }
  const Eigen::Vector3d x = AtA.ldlt().solve(Atb);
  const Eigen::Vector2d c(-x(0) / 2, -x(1) / 2);
  const double r2 = c.squaredNorm() - x(2);
  if (!(r2 > 0) || !x.allFinite()) return fit;
  fit.center = c + mean;
  fit.radius = std::sqrt(r2);
  double sum2 = 0.0;
  for (const auto& p : points) {
    const double e = (p - fit.center).norm() - fit.radius;
    sum2 += e * e;
  }
  fit.rms = std::sqrt(sum2 / static_cast<double>(points.size()));
  fit.ok = true;
  return fit;
}

RectangleFit fit_rectangle(const std::vector<Eigen::Vector2d>& points, int threads) {
  if (points.size() < 4) return {};
  // Orientation of the minimum-area bounding rectangle: coarse scan, then refine.
  constexpr int kYaws = 180;
  std::vector<double> areas(kYaws);
  parallel_for(
      kYaws, threads,
      [&](std::size_t begin, std::size_t end, std::size_t) {
        for (std::size_t i = begin; i < end; ++i) areas[i] = bounding_area(points, M_PI_2 * static_cast<double>(i) / kYaws);
      },
      points.size() > 2000 ? 1 : kYaws);
  double best = 0.0, best_area = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kYaws; ++i) {
    const double yaw = M_PI_2 * i / kYaws;
    const double a = areas[static_cast<std::size_t>(i)];
    if (a < best_area) {
      best_area = a;
      best = yaw;
    }
  }
  for (double step = M_PI_2 / 360.0; step > 1e-5; step /= 4) {
    for (const double yaw : {best - step, best + step}) {
      const double a = bounding_area(points, yaw);
      if (a < best_area) {
        best_area = a;
        best = yaw;
      }
    }
  }
  // The minimum-area yaw, or the sharpest projections' where its sides fit the points better:
  // judged by the median distance to the nearest side, as the stray points would sway an rms.
  const auto median_distance = [&](const RectangleFit& f) {
    if (!f.ok) return std::numeric_limits<double>::infinity();
    const double c = std::cos(f.yaw), s = std::sin(f.yaw);
    std::vector<double> d;
    d.reserve(points.size());
    for (const auto& p : points) {
      const Eigen::Vector2d q = p - f.center;
      const double u = std::abs(c * q.x() + s * q.y()), v = std::abs(-s * q.x() + c * q.y());
      d.push_back(std::min(std::abs(u - 0.5 * f.size.x()), std::abs(v - 0.5 * f.size.y())));
    }
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    return d[d.size() / 2];
  };
  const RectangleFit by_area = fit_sides(points, best);
  // The histogram's bins place that yaw within a degree or so: the sides' own fit settles it.
  const double sharpest = sharpest_projection_yaw(points);
  RectangleFit by_faces;
  double by_faces_distance = std::numeric_limits<double>::infinity();
  for (int k = -8; k <= 8; ++k) {
    const RectangleFit f = fit_sides(points, sharpest + k * M_PI / 720.0);
    const double distance = median_distance(f);
    if (distance < by_faces_distance) {
      by_faces = f;
      by_faces_distance = distance;
    }
  }
  return by_faces_distance < median_distance(by_area) ? by_faces : by_area;
}

}  // namespace tlsbim::proc

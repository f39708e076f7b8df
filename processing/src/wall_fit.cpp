// One wall plane by RANSAC with a normal constraint (paper: "Wall segmentation"): three
// points define a plane; its support counts points within a DIN 18202 flatness tolerance
// whose normal is within 15 deg of the hypothesis; the best plane after 1000 iterations is
// refined by least squares over its inliers. Points are grouped in 5 cm cells of the wall's
// frame to give each a PCA normal (the paper's voxel space) and to keep sampling cheap.
#include "wall_fit.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "tlsbim/common/log.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/processing/fitting.hpp"

namespace tlsbim::proc::detail {
namespace {

// The coarsest cell a sparse wall is fitted with (see fit_wall).
constexpr double kMaxWallCell = 0.6;


struct Cell {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  int count = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  bool planar = false;
};

std::uint64_t cell_key(double u, double z, double w, double cell_u, double cell_z, double depth) {
  const auto iu = static_cast<std::int64_t>(std::floor(u / cell_u)) + (1 << 20);
  const auto iz = static_cast<std::int64_t>(std::floor(z / cell_z)) + (1 << 20);
  const auto iw = static_cast<std::int64_t>(std::floor(w / depth + 0.5)) + (1 << 20);
  return (static_cast<std::uint64_t>(iu) << 42) | (static_cast<std::uint64_t>(iz) << 21) | static_cast<std::uint64_t>(iw);
}

// Unoriented normals a and b are within the angle whose cosine is `cos_max`.
bool within(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double cos_max) { return std::abs(a.dot(b)) >= cos_max; }

// The vertical plane through `points` (least squares in the floor plan: the smallest
// principal direction of their x, y): walls stand on a level floor (levelled scans, slabs
// within 0.1 rad), and a free tilt on a short or sparse wall only adds the noise's error.
PlaneFit fit_vertical_plane(const std::vector<Eigen::Vector3d>& points) {
  PlaneFit out;
  if (points.size() < 3) return out;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p.head<2>();
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : points) cov += (p.head<2>() - mean) * (p.head<2>() - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  if (!(eig.eigenvalues()(1) > 0.0)) return out;
  const Eigen::Vector2d n = eig.eigenvectors().col(0);
  out.plane << n.x(), n.y(), 0.0, -n.dot(mean);
  double sum2 = 0.0;
  for (const auto& p : points) sum2 += std::pow(n.dot(p.head<2>() - mean), 2);
  out.rms = std::sqrt(sum2 / static_cast<double>(points.size()));
  out.ok = true;
  return out;
}

WallFit fit_wall_with_cells(const PointCloud& cloud, const std::vector<std::size_t>& band, const WallCandidate& candidate,
                            double z_floor, double z_ceiling, double length, const StructureConfig& config, const StructureScale& scale,
                            std::uint64_t seed, double cell_u, double cell_z) {
  WallFit fit;
  const Eigen::Vector3d origin(candidate.point.x(), candidate.point.y(), 0.0);
  const Eigen::Vector3d u_axis(candidate.direction.x(), candidate.direction.y(), 0.0);
  const Eigen::Vector3d w_axis(candidate.inward.x(), candidate.inward.y(), 0.0);
  const double cos_max = std::cos(config.normal_tolerance_deg * M_PI / 180.0);

  // Cells with their PCA normals.
  std::unordered_map<std::uint64_t, int> cell_of_key;
  std::vector<Cell> cells;
  std::vector<int> cell_of_point(band.size(), -1);
  for (std::size_t k = 0; k < band.size(); ++k) {
    const Eigen::Vector3d p = cloud.points[band[k]].cast<double>();
    if (p.z() < z_floor + scale.slab_clearance_m || p.z() > z_ceiling - scale.slab_clearance_m) continue;
    const Eigen::Vector3d q = p - origin;
    const auto [it, fresh] = cell_of_key.emplace(cell_key(q.dot(u_axis), p.z(), q.dot(w_axis), cell_u, cell_z, scale.wall_cell_depth_m),
                                                 static_cast<int>(cells.size()));
    if (fresh) cells.emplace_back();
    Cell& c = cells[static_cast<std::size_t>(it->second)];
    c.sum += q;
    c.outer += q * q.transpose();
    ++c.count;
    cell_of_point[k] = it->second;
  }
  std::vector<int> planar;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    Cell& c = cells[i];
    if (c.count < 6) continue;
    c.centroid = c.sum / c.count;
    const Eigen::Matrix3d cov = c.outer / c.count - c.centroid * c.centroid.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    c.normal = eig.eigenvectors().col(0);
    c.planar = eig.eigenvalues()(0) < 0.1 * eig.eigenvalues()(1);
    if (c.planar && within(c.normal, w_axis, cos_max)) planar.push_back(static_cast<int>(i));
  }
  if (planar.size() < 3) {
    fit.why = "too few planar patches (" + std::to_string(planar.size()) + ") near the wall line";
    return fit;
  }

  // RANSAC over the cells' centroids, support weighted by each cell's point count.
  const double din = din18202_tolerance(config.flatness, std::min(length, config.flatness_measuring_distance));
  Rng rng(seed);
  Eigen::Vector4d best(0, 0, 0, 0);
  double best_support = -1.0;
  const auto pick = [&]() { return cells[static_cast<std::size_t>(planar[static_cast<std::size_t>(rng.next() % planar.size())])].centroid; };
  for (int iteration = 0; iteration < config.ransac_iterations; ++iteration) {
    const Eigen::Vector3d a = pick(), b = pick(), c = pick();
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-9) continue;
    n.normalize();
    if (!within(n, w_axis, cos_max)) continue;
    if (n.dot(w_axis) < 0) n = -n;
    const double d = -n.dot(a);
    double support = 0.0;
    for (const int i : planar) {
      const Cell& cell = cells[static_cast<std::size_t>(i)];
      if (std::abs(n.dot(cell.centroid) + d) < din && within(cell.normal, n, cos_max)) support += cell.count;
    }
    if (support > best_support) {
      best_support = support;
      best << n, d;
    }
  }
  if (best_support <= 0) {
    fit.why = "RANSAC found no plane within " + std::to_string(config.normal_tolerance_deg) + " deg of the wall line";
    return fit;
  }

  // Noise across this wall, then least-squares refinement over the inliers.
  const auto distance = [&](std::size_t k, const Eigen::Vector4d& plane) {
    return plane.head<3>().dot(cloud.points[band[k]].cast<double>() - origin) + plane.w();
  };
  // Robust: 1.4826 x the median absolute deviation of the distances within max(1 cm, 3 sigma) of the
  // RANSAC plane, so that a door leaf or a molding a few cm off does not count as noise.
  std::vector<float> near;
  const double near_window = std::max(0.01, 3.0 * scale.noise_m);
  for (std::size_t k = 0; k < band.size(); ++k) {
    if (cell_of_point[k] < 0) continue;
    const double e = distance(k, best);
    if (std::abs(e) < near_window) near.push_back(static_cast<float>(e));
  }
  if (near.size() < 10) {
    fit.why = "no points on the RANSAC plane";
    return fit;
  }
  const auto median = [](std::vector<float> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return static_cast<double>(v[v.size() / 2]);
  };
  const double centre = median(near);
  for (auto& e : near) e = static_cast<float>(std::abs(e - centre));
  fit.sigma = 1.4826 * median(near);
  fit.threshold = std::max(din, 3.0 * fit.sigma);

  Eigen::Vector4d plane = best;
  std::vector<Eigen::Vector3d> inliers;
  // Near its two ends a wall meets the next one: the neighbour's points within the inlier
  // band of this plane lie on one side of it and turn a short wall (0.55 m at 10 mm noise:
  // 1.6 deg). The fit leaves out the ends, as far as the noise blurs a corner.
  const double end_margin = std::min(std::max(0.05, 3.0 * scale.noise_m), 0.25 * (candidate.u1 - candidate.u0));
  for (int iteration = 0; iteration < 3; ++iteration) {
    inliers.clear();
    for (std::size_t k = 0; k < band.size(); ++k) {
      const int ci = cell_of_point[k];
      if (ci < 0) continue;
      const double u = (cloud.points[band[k]].cast<double>() - origin).dot(u_axis);
      if (u < candidate.u0 + end_margin || u > candidate.u1 - end_margin) continue;
      const Cell& cell = cells[static_cast<std::size_t>(ci)];
      if (!cell.planar || !within(cell.normal, plane.head<3>(), cos_max)) continue;
      if (std::abs(distance(k, plane)) < fit.threshold) inliers.push_back(cloud.points[band[k]].cast<double>() - origin);
    }
    const PlaneFit ls = config.vertical_walls ? fit_vertical_plane(inliers) : fit_plane(inliers);
    spdlog::debug("wall fit: iteration {} threshold {:.4f} sigma {:.4f} inliers {} plane ({:.4f} {:.4f} {:.5f} {:.4f}) rms {:.4f}", iteration,
                  fit.threshold, fit.sigma, inliers.size(), plane.x(), plane.y(), plane.z(), plane.w(), ls.rms);
    if (!ls.ok) break;
    plane = ls.plane;
    if (plane.head<3>().dot(w_axis) < 0) plane = -plane;
  }
  double sum = 0.0, sum2 = 0.0, along = 0.0, along2 = 0.0;
  for (const auto& q : inliers) {
    const double e = plane.head<3>().dot(q) + plane.w();
    sum += std::abs(e);
    sum2 += e * e;
    along += q.dot(u_axis);
    along2 += q.dot(u_axis) * q.dot(u_axis);
  }
  fit.inliers = inliers.size();
  if (fit.inliers < 30) {  // a vertical plane has two degrees of freedom: 30 points pin it
    fit.why = "only " + std::to_string(fit.inliers) + " points on the wall plane";
    return fit;
  }
  fit.delta = sum / static_cast<double>(fit.inliers);
  fit.rms = std::sqrt(sum2 / static_cast<double>(fit.inliers));
  const double mean_along = along / static_cast<double>(fit.inliers);
  fit.along_spread = std::sqrt(std::max(0.0, along2 / static_cast<double>(fit.inliers) - mean_along * mean_along));
  // Back to world coordinates: n.(x - o) + d = 0  ->  n.x + (d - n.o) = 0.
  fit.plane << plane.head<3>(), plane.w() - plane.head<3>().dot(origin);
  fit.ok = true;
  return fit;
}

}  // namespace

// The cells come from the cloud's sparse end (StructureScale), but a wall far from every
// station at grazing incidence is sparser still (the end wall of a long corridor at 1 deg
// steps: 10 cm between points, one or two per cell): where no plane is found, the cells are
// doubled, up to twice, as long as the wall holds a few of them. A short face seen at grazing
// incidence holds too few for that (a pilaster's 0.48 m front 2.6 m from the stations at
// 73 deg and 1 deg steps: columns 13-16 cm apart, one per cell, and a single column has no
// normal): then its cells span half its length, so that each holds two or three columns, and
// stack up its height.
WallFit fit_wall(const PointCloud& cloud, const std::vector<std::size_t>& band, const WallCandidate& candidate,
                 double z_floor, double z_ceiling, double length, const StructureConfig& config, const StructureScale& scale,
                 std::uint64_t seed) {
  const double cell = scale.wall_cell_m;
  WallFit first = fit_wall_with_cells(cloud, band, candidate, z_floor, z_ceiling, length, config, scale, seed, cell, cell);
  double cell_m = cell;
  for (int doubling = 0; !first.ok && doubling < 2; ++doubling) {
    cell_m *= 2.0;
    if (cell_m > 0.25 * length || cell_m > kMaxWallCell) break;
    WallFit coarser = fit_wall_with_cells(cloud, band, candidate, z_floor, z_ceiling, length, config, scale, seed, cell_m, cell_m);
    if (coarser.ok) return coarser;
  }
  if (!first.ok && 0.5 * length > cell && 0.5 * length <= kMaxWallCell) {
    WallFit halves = fit_wall_with_cells(cloud, band, candidate, z_floor, z_ceiling, length, config, scale, seed, 0.5 * length, cell);
    if (halves.ok) return halves;
  }
  return first;
}

bool on_wall(const WallFit& fit, const Eigen::Vector3f& p) {
  return std::abs(fit.plane.head<3>().dot(p.cast<double>()) + fit.plane.w()) < fit.threshold;
}

}  // namespace tlsbim::proc::detail

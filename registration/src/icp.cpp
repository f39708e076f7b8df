#include "tlsbim/registration/icp.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <spdlog/spdlog.h>

#include "parallel.hpp"
#include "tlsbim/registration/voxel_grid.hpp"

namespace tlsbim::reg {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;

// The normal equations of one iteration, summed over the correspondences.
struct Accumulator {
  Matrix6d H = Matrix6d::Zero();       // sum w J^T J
  Vector6d g = Vector6d::Zero();       // sum w J r
  Matrix6d H_inliers = Matrix6d::Zero();  // sum J^T J over inliers (information)
  double weight_sum = 0.0;             // sum of robust weights: the consensus score
  double inlier_r2 = 0.0;
  std::size_t pairs = 0, inliers = 0;

  void add(const Accumulator& o) {
    H += o.H;
    g += o.g;
    H_inliers += o.H_inliers;
    weight_sum += o.weight_sum;
    inlier_r2 += o.inlier_r2;
    pairs += o.pairs;
    inliers += o.inliers;
  }
};

// One linearisation of the point-to-plane error at T over the source subset.
Accumulator linearise(const ScanPyramid::Level& target, const ScanPyramid::Level& source, const std::vector<std::size_t>& subset,
                      const Pose& T, const IcpLevel& level, const IcpConfig& config) {
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  const float max_d2 = static_cast<float>(level.max_correspondence_m * level.max_correspondence_m);
  const auto spacing_reach = static_cast<float>(config.correspondence_spacings * config.angular_step_rad);
  const double k2 = level.kernel_scale_m * level.kernel_scale_m;
  const double inlier_limit = 3.0 * level.kernel_scale_m;
  const float min_cos = static_cast<float>(config.min_normal_cos);
  const auto& src = source.tree.points();
  const auto& dst = target.tree.points();
  const std::size_t workers = detail::worker_count(subset.size(), config.threads);
  std::vector<Accumulator> partial(workers);
  detail::parallel_for(subset.size(), config.threads, [&](std::size_t begin, std::size_t end, std::size_t worker) {
    Accumulator& acc = partial[worker];
    for (std::size_t s = begin; s < end; ++s) {
      const std::size_t i = subset[s];
      const Eigen::Vector3f p = R * src[i] + t;
      std::uint32_t j = 0;
      float d2 = 0.0f;
      float bound2 = max_d2;
      if (spacing_reach > 0.0f) {
        const float reach = spacing_reach * std::max(src[i].norm(), p.norm());  // ranges from both scanners
        bound2 = std::max(bound2, reach * reach);
      }
      if (!target.tree.nearest(p, bound2, j, d2)) continue;
      const Eigen::Vector3f& n = target.normals[j];
      if (n.squaredNorm() < 0.5f) continue;  // no normal there (corner, clutter)
      const Eigen::Vector3f& ns = source.normals[i];
      if (ns.squaredNorm() < 0.5f || (R * ns).dot(n) < min_cos) continue;
      const Eigen::Vector3d pd = p.cast<double>(), nd = n.cast<double>();
      const double r = nd.dot(pd - dst[j].cast<double>());
      Vector6d J;
      J << pd.cross(nd), nd;
      const double r2 = r * r;
      const double wk = k2 / (k2 + r2);
      const double w = wk * wk;  // Geman-McClure IRLS weight
      acc.H.noalias() += w * J * J.transpose();
      acc.g.noalias() += w * r * J;
      acc.weight_sum += w;
      ++acc.pairs;
      if (std::abs(r) <= inlier_limit) {
        acc.H_inliers.noalias() += J * J.transpose();
        acc.inlier_r2 += r2;
        ++acc.inliers;
      }
    }
  });
  for (std::size_t w = 1; w < workers; ++w) partial[0].add(partial[w]);
  return partial[0];
}

Pose exp_left(const Vector6d& delta) {
  Pose E = Pose::Identity();
  const Eigen::Vector3d omega = delta.head<3>();
  const double angle = omega.norm();
  if (angle > 1e-12) E.linear() = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
  E.translation() = delta.tail<3>();
  return E;
}

struct LevelOutcome {
  Pose T;
  Accumulator last;
  int iterations = 0;
  bool converged = false;
  bool failed = false;  // too few pairs to solve
};

LevelOutcome run_level(const ScanPyramid::Level& target, const ScanPyramid::Level& source, const IcpLevel& level, Pose T,
                       const IcpConfig& config) {
  LevelOutcome out;
  const std::vector<std::size_t> subset = strided_subset(source.tree.size(), level.max_source_points);
  // Where sparse or noisy data make correspondences flip between iterations the update never
  // vanishes but the pose stops going anywhere: settled when the last kSettle poses stay
  // within settled_factor times the convergence thresholds of the last one, and the updates
  // went back and forth (their path three times the net move) rather than one way.
  constexpr int kSettle = 6;
  std::vector<Pose> recent;
  std::vector<double> steps;
  for (int it = 0; it < level.max_iterations; ++it) {
    Accumulator acc = linearise(target, source, subset, T, level, config);
    out.last = acc;
    ++out.iterations;
    if (acc.pairs < 6) {
      out.failed = true;
      break;
    }
    // A light Levenberg damping keeps a degenerate direction (a corridor's axis) from
    // jumping; it is negligible wherever the geometry constrains the pose.
    Matrix6d A = acc.H;
    A.diagonal().array() += 1e-9 * std::max(1e-12, A.diagonal().maxCoeff());
    const Vector6d delta = A.ldlt().solve(-acc.g);
    if (!delta.allFinite()) {
      out.failed = true;
      break;
    }
    T = orthonormalised(exp_left(delta) * T);
    if (delta.head<3>().norm() < config.converged_rotation_rad && delta.tail<3>().norm() < config.converged_translation_m) {
      out.converged = true;
      break;
    }
    recent.push_back(T);
    steps.push_back(delta.tail<3>().norm());
    if (recent.size() > kSettle) {
      recent.erase(recent.begin());
      steps.erase(steps.begin());
    }
    if (recent.size() == kSettle && config.settled_factor > 0.0) {
      // Oscillating, not creeping: the net move over the window small, and small against the
      // path the updates took (a pose sliding along a corridor's axis is not settled).
      bool settled = true;
      for (const Pose& P : recent) {
        settled = settled && (P.translation() - T.translation()).norm() < config.settled_factor * config.converged_translation_m &&
                  Eigen::AngleAxisd(P.linear().transpose() * T.linear()).angle() < config.settled_factor * config.converged_rotation_rad;
      }
      double path = 0.0;
      for (std::size_t k = 1; k < steps.size(); ++k) path += steps[k];
      settled = settled && (recent.front().translation() - T.translation()).norm() < 0.3 * path;
      if (settled) {
        out.converged = true;
        break;
      }
    }
  }
  out.T = T;
  if (spdlog::should_log(spdlog::level::trace)) {
    const Eigen::AngleAxisd aa(T.linear());
    spdlog::trace("icp level voxel {:.3f}: {} iterations{}, {} pairs, {} inliers, consensus {:.1f}, t = ({:.4f}, {:.4f}, {:.4f}), angle {:.4f} deg",
                  level.voxel_size, out.iterations, out.converged ? " converged" : "", out.last.pairs, out.last.inliers, out.last.weight_sum,
                  T.translation().x(), T.translation().y(), T.translation().z(), rad_to_deg(aa.angle()));
  }
  return out;
}

double block_condition(const Eigen::Matrix3d& M) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(M, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d l = eig.eigenvalues();
  return l(2) > 0.0 ? std::max(0.0, l(0)) / l(2) : 0.0;
}

Pose rotate_about_target_z(const Pose& T, double yaw) {
  Pose out = T;
  out.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T.linear();
  return out;  // the source origin stays where it was
}

}  // namespace

Pose orthonormalised(const Pose& T) {
  Pose out = Pose::Identity();
  out.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
  out.translation() = T.translation();
  return out;
}

Result<ScanPyramid> build_pyramid(const PointCloud& cloud_scan, const IcpConfig& config) {
  if (config.levels.empty()) return make_error(Errc::invalid_argument, "ICP configuration has no levels");
  for (std::size_t l = 1; l < config.levels.size(); ++l) {
    if (config.levels[l].voxel_size > config.levels[l - 1].voxel_size) {
      return make_error(Errc::invalid_argument, "ICP levels must go from coarse to fine (level " + std::to_string(l) + ")");
    }
  }
  if (cloud_scan.empty()) return make_error(Errc::invalid_argument, "cannot prepare an empty cloud for registration");
  ScanPyramid pyramid;
  pyramid.levels.resize(config.levels.size());
  // The finest level from the scan, each coarser one from the level below it.
  PointCloud level_cloud;
  level_cloud.points = cloud_scan.points;
  for (std::size_t k = config.levels.size(); k-- > 0;) {
    auto voxels = voxel_downsample(level_cloud, config.levels[k].voxel_size, config.threads);
    if (!voxels) return std::move(voxels).error();
    level_cloud = std::move(voxels.value());
    if (level_cloud.empty()) return make_error(Errc::invalid_argument, "the cloud has no finite points");
    ScanPyramid::Level& L = pyramid.levels[k];
    L.voxel_size = config.levels[k].voxel_size;
    L.tree = KdTree(level_cloud.points);
    NormalConfig normals = config.normals;
    normals.threads = config.threads;
    if (normals.max_radius <= 0.0f) normals.max_radius = static_cast<float>(4.0 * L.voxel_size);
    if (config.angular_step_rad > 0.0 && normals.radius_spacings <= 0.0f) {
      normals.radius_spacings = static_cast<float>(config.normal_radius_spacings);
      normals.angular_step_rad = static_cast<float>(config.angular_step_rad);
    }
    L.normals = estimate_normals(L.tree, Eigen::Vector3f::Zero(), normals);
  }
  return pyramid;
}

Result<IcpResult> align(const ScanPyramid& target, const ScanPyramid& source, const Pose& T_target_source_guess,
                        const IcpConfig& config, std::size_t first_level) {
  const std::size_t levels = config.levels.size();
  if (levels == 0) return make_error(Errc::invalid_argument, "ICP configuration has no levels");
  if (target.levels.size() != levels || source.levels.size() != levels) {
    return make_error(Errc::invalid_argument, "ICP: pyramids have " + std::to_string(target.levels.size()) + " and " +
                                                  std::to_string(source.levels.size()) + " levels, the configuration " +
                                                  std::to_string(levels));
  }
  if (target.finest().empty() || source.finest().empty()) return make_error(Errc::invalid_argument, "ICP: empty target or source");
  if (first_level >= levels) return make_error(Errc::invalid_argument, "ICP: first level beyond the last");
  if (!T_target_source_guess.matrix().allFinite()) return make_error(Errc::invalid_argument, "ICP: initial guess is not finite");

  IcpResult result;
  Pose T = orthonormalised(T_target_source_guess);
  const bool gated = config.gate_m > 0.0 || config.gate_rel > 0.0;
  const double gate = config.gate_m + config.gate_rel * T_target_source_guess.translation().norm();
  auto outside_gate = [&](const Pose& candidate) {
    return gated && (candidate.translation() - T_target_source_guess.translation()).norm() > gate;
  };
  std::size_t level = first_level;
  // Coarse hypotheses: the odometry heading can be off by many degrees after a long leg, and
  // its position by more than the coarsest level reaches, beyond ICP's basin of convergence;
  // the hypothesis with the largest robust consensus wins.
  const bool yaw_search = config.yaw_search_deg > 0.0 && config.yaw_search_step_deg > 0.0;
  const bool shift_search = config.translation_search_m > 0.0 && config.translation_search_step_m > 0.0;
  if (yaw_search || shift_search) {
    const double yaw_range = std::min(config.yaw_search_deg, 180.0);
    const int yaw_steps = yaw_search ? static_cast<int>(std::floor(yaw_range / config.yaw_search_step_deg + 1e-9)) : 0;
    // A full turn: -180 and +180 deg are the same hypothesis.
    const bool full_turn = yaw_search && yaw_steps * config.yaw_search_step_deg >= 180.0 - 1e-9;
    const int shift_steps = shift_search ? static_cast<int>(std::floor(config.translation_search_m / config.translation_search_step_m + 1e-9)) : 0;
    const double r2 = config.translation_search_m * config.translation_search_m + 1e-9;
    // Each hypothesis runs a light version of the level; the winner then runs it in full.
    IcpLevel light = config.levels[level];
    light.max_source_points = std::min<std::size_t>(light.max_source_points, 1500);
    light.max_iterations = std::min(light.max_iterations, 15);
    std::vector<Pose> starts;
    for (int sx = -shift_steps; sx <= shift_steps; ++sx) {
      for (int sy = -shift_steps; sy <= shift_steps; ++sy) {
        const Eigen::Vector3d shift(sx * config.translation_search_step_m, sy * config.translation_search_step_m, 0.0);
        if (shift.squaredNorm() > r2) continue;  // a disc around the guess
        for (int s = full_turn ? 1 - yaw_steps : -yaw_steps; s <= yaw_steps; ++s) {
          Pose start = rotate_about_target_z(T, deg_to_rad(s * config.yaw_search_step_deg));
          start.translation() += shift;
          starts.push_back(start);
        }
      }
    }
    // The hypotheses are independent (and each too small to split): side by side, judged in
    // their order, so the first of equal consensus wins whatever the thread count.
    std::vector<LevelOutcome> outcomes(starts.size());
    parallel_for_each_index(starts.size(), config.threads, [&](std::size_t h) {
      outcomes[h] = run_level(target.levels[level], source.levels[level], light, starts[h], config);
    });
    double best_score = -1.0;
    Pose best = T;
    for (const LevelOutcome& o : outcomes) {
      result.iterations += o.iterations;
      if (!o.failed && !outside_gate(o.T) && o.last.weight_sum > best_score) {
        best_score = o.last.weight_sum;
        best = o.T;
      }
    }
    T = best;
  }
  LevelOutcome o;
  for (; level < levels; ++level) {
    o = run_level(target.levels[level], source.levels[level], config.levels[level], T, config);
    result.iterations += o.iterations;
    if (o.failed) break;
    T = o.T;
  }
  if (level < levels || o.failed) {
    result.T_target_source = T;
    result.message = "too few correspondences at level " + std::to_string(std::min(level, levels - 1)) + " (voxel " +
                     std::to_string(config.levels[std::min(level, levels - 1)].voxel_size) + " m)";
    return result;
  }
  result.T_target_source = T;
  const Accumulator& a = o.last;
  const std::size_t used = strided_subset(source.finest().size(), config.levels.back().max_source_points).size();
  result.inliers = a.inliers;
  result.overlap = used > 0 ? static_cast<double>(a.inliers) / static_cast<double>(used) : 0.0;
  result.rmse = a.inliers > 0 ? std::sqrt(a.inlier_r2 / static_cast<double>(a.inliers)) : 0.0;
  const double sigma2 = std::max(result.rmse * result.rmse, 1e-12);
  result.information = a.H_inliers / sigma2;
  result.condition = std::min(block_condition(a.H_inliers.topLeftCorner<3, 3>()), block_condition(a.H_inliers.bottomRightCorner<3, 3>()));
  char moved[160];
  std::snprintf(moved, sizeof moved, "moved %.3f m from the guess, beyond the gate of %.3f m",
                (T.translation() - T_target_source_guess.translation()).norm(), gate);
  if (outside_gate(T)) {
    result.message = moved;
  } else if (!o.converged) {
    result.message = "no convergence in " + std::to_string(config.levels.back().max_iterations) + " iterations at the finest level";
  } else if (a.inliers < config.min_inliers) {
    result.message = "only " + std::to_string(a.inliers) + " inliers (need " + std::to_string(config.min_inliers) + ")";
  } else if (!(result.condition > 1e-9)) {
    result.message = "degenerate geometry: the information matrix is singular";
  } else {
    result.converged = true;
  }
  return result;
}

Result<IcpResult> align_clouds(const PointCloud& target, const PointCloud& source, const Pose& T_target_source_guess,
                               const IcpConfig& config) {
  if (target.empty()) return make_error(Errc::invalid_argument, "ICP: the target cloud is empty");
  if (source.empty()) return make_error(Errc::invalid_argument, "ICP: the source cloud is empty");
  auto t = build_pyramid(target, config);
  if (!t) return std::move(t).error();
  auto s = build_pyramid(source, config);
  if (!s) return std::move(s).error();
  return align(*t, *s, T_target_source_guess, config);
}

}  // namespace tlsbim::reg

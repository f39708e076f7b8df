#include "tlsbim/registration/pose_graph.hpp"

#include <ceres/autodiff_cost_function.h>
#include <ceres/autodiff_manifold.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/rotation.h>
#include <ceres/solver.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <queue>
#include <string>

namespace tlsbim::reg {
namespace {

// Parameter block of a pose: [qw, qx, qy, qz, tx, ty, tz] (Ceres' quaternion order).
using PoseBlock = std::array<double, 7>;

PoseBlock to_block(const Pose& T) {
  const Eigen::Quaterniond q(T.linear());
  return {q.w(), q.x(), q.y(), q.z(), T.translation().x(), T.translation().y(), T.translation().z()};
}

Pose from_block(const PoseBlock& b) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::Quaterniond(b[0], b[1], b[2], b[3]).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(b[4], b[5], b[6]);
  return T;
}

template <typename T>
void cross(const T* a, const T* b, T* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

// SE(3) with the right retraction x (+) delta = x * Exp(delta), delta = [omega; v]. The
// closed forms switch to their Taylor series near zero so that automatic differentiation
// stays finite at delta = 0, where Ceres evaluates the Jacobians.
struct Se3Functor {
  template <typename T>
  bool Plus(const T* x, const T* delta, T* x_plus_delta) const {
    const T* w = delta;
    const T* v = delta + 3;
    const T theta2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    T k, c, B, C;  // quaternion: [c, k w]; V = I + B [w]x + C [w]x^2
    if (theta2 > T(1e-10)) {
      using std::cos;
      using std::sin;
      using std::sqrt;
      const T theta = sqrt(theta2);
      k = sin(theta / T(2)) / theta;
      c = cos(theta / T(2));
      B = (T(1) - cos(theta)) / theta2;
      C = (theta - sin(theta)) / (theta2 * theta);
    } else {
      k = T(0.5) - theta2 / T(48);
      c = T(1) - theta2 / T(8);
      B = T(0.5) - theta2 / T(24);
      C = T(1.0 / 6.0) - theta2 / T(120);
    }
    const T dq[4] = {c, k * w[0], k * w[1], k * w[2]};
    ceres::QuaternionProduct(x, dq, x_plus_delta);
    T wv[3], wwv[3];
    cross(w, v, wv);
    cross(w, wv, wwv);
    const T Vv[3] = {v[0] + B * wv[0] + C * wwv[0], v[1] + B * wv[1] + C * wwv[1], v[2] + B * wv[2] + C * wwv[2]};
    T RVv[3];
    ceres::UnitQuaternionRotatePoint(x, Vv, RVv);
    for (int i = 0; i < 3; ++i) x_plus_delta[4 + i] = x[4 + i] + RVv[i];
    return true;
  }

  // y (-) x = Log(x^-1 * y).
  template <typename T>
  bool Minus(const T* y, const T* x, T* y_minus_x) const {
    const T x_conj[4] = {x[0], -x[1], -x[2], -x[3]};
    T q[4];
    ceres::QuaternionProduct(x_conj, y, q);
    if (q[0] < T(0)) {
      for (auto& e : q) e = -e;
    }
    const T dt[3] = {y[4] - x[4], y[5] - x[5], y[6] - x[6]};
    T t[3];
    ceres::UnitQuaternionRotatePoint(x_conj, dt, t);
    const T s2 = q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    T f;  // omega = f * vec(q)
    if (s2 > T(1e-10)) {
      using std::atan2;
      using std::sqrt;
      const T s = sqrt(s2);
      f = T(2) * atan2(s, q[0]) / s;
    } else {
      f = T(2) / q[0] - T(2) * s2 / (T(3) * q[0] * q[0] * q[0]);
    }
    T* w = y_minus_x;
    for (int i = 0; i < 3; ++i) w[i] = f * q[1 + i];
    const T theta2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    T D;  // V^-1 = I - 1/2 [w]x + D [w]x^2
    if (theta2 > T(1e-10)) {
      using std::cos;
      using std::sin;
      using std::sqrt;
      const T theta = sqrt(theta2);
      D = (T(1) - theta * sin(theta) / (T(2) * (T(1) - cos(theta)))) / theta2;
    } else {
      D = T(1.0 / 12.0) + theta2 / T(720);
    }
    T wt[3], wwt[3];
    cross(w, t, wt);
    cross(w, wt, wwt);
    for (int i = 0; i < 3; ++i) y_minus_x[3 + i] = t[i] - T(0.5) * wt[i] + D * wwt[i];
    return true;
  }
};

// A node levelled by its compensator: its frame's z axis in the world, R e_z, deviates from
// the world's z by the two components that are its residual tilt, over the reading's sigma.
struct LevelCost {
  explicit LevelCost(double sigma_rad) : inv_sigma(1.0 / sigma_rad) {}
  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const T z[3] = {T(0), T(0), T(1)};
    T up[3];
    ceres::UnitQuaternionRotatePoint(pose, z, up);
    residual[0] = up[0] * T(inv_sigma);
    residual[1] = up[1] * T(inv_sigma);
    return true;
  }
  double inv_sigma;
};

// Edge residual L^T e with e = [2 vec(q_E); t_E], E = (T_i^-1 T_j) T_ij^-1: the ICP's left
// perturbation in the `from` frame, to first order, so the ICP information applies.
struct EdgeCost {
  EdgeCost(const Pose& T_from_to, const Matrix6d& sqrt_information) : sqrt_information_(sqrt_information) {
    const Eigen::Quaterniond q(T_from_to.linear());
    q_meas_inv_ = {q.w(), -q.x(), -q.y(), -q.z()};
    t_meas_ = {T_from_to.translation().x(), T_from_to.translation().y(), T_from_to.translation().z()};
  }

  template <typename T>
  bool operator()(const T* pose_i, const T* pose_j, T* residual) const {
    const T qi_conj[4] = {pose_i[0], -pose_i[1], -pose_i[2], -pose_i[3]};
    T q_ij[4];
    ceres::QuaternionProduct(qi_conj, pose_j, q_ij);
    const T dt[3] = {pose_j[4] - pose_i[4], pose_j[5] - pose_i[5], pose_j[6] - pose_i[6]};
    T t_ij[3];
    ceres::UnitQuaternionRotatePoint(qi_conj, dt, t_ij);
    const T qm_inv[4] = {T(q_meas_inv_[0]), T(q_meas_inv_[1]), T(q_meas_inv_[2]), T(q_meas_inv_[3])};
    T q_e[4];
    ceres::QuaternionProduct(q_ij, qm_inv, q_e);
    const T tm[3] = {T(t_meas_[0]), T(t_meas_[1]), T(t_meas_[2])};
    T R_tm[3];
    ceres::UnitQuaternionRotatePoint(q_e, tm, R_tm);
    const T sign = q_e[0] < T(0) ? T(-2) : T(2);
    T e[6] = {sign * q_e[1], sign * q_e[2], sign * q_e[3], t_ij[0] - R_tm[0], t_ij[1] - R_tm[1], t_ij[2] - R_tm[2]};
    for (int r = 0; r < 6; ++r) {
      residual[r] = T(0);
      for (int c = 0; c < 6; ++c) residual[r] += T(sqrt_information_(r, c)) * e[c];
    }
    return true;
  }

  Matrix6d sqrt_information_;
  std::array<double, 4> q_meas_inv_;
  std::array<double, 3> t_meas_;
};

std::vector<bool> reachable(std::size_t nodes, const std::vector<PoseGraphEdge>& edges, const std::vector<bool>& active, int anchor) {
  std::vector<std::vector<int>> adjacent(nodes);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    if (!active[e]) continue;
    adjacent[static_cast<std::size_t>(edges[e].from)].push_back(edges[e].to);
    adjacent[static_cast<std::size_t>(edges[e].to)].push_back(edges[e].from);
  }
  std::vector<bool> seen(nodes, false);
  std::queue<int> open;
  seen[static_cast<std::size_t>(anchor)] = true;
  open.push(anchor);
  while (!open.empty()) {
    const int n = open.front();
    open.pop();
    for (int m : adjacent[static_cast<std::size_t>(n)]) {
      if (!seen[static_cast<std::size_t>(m)]) {
        seen[static_cast<std::size_t>(m)] = true;
        open.push(m);
      }
    }
  }
  return seen;
}

Matrix6d upper_sqrt(const Matrix6d& information) {
  // information = L L^T, residual = L^T e so that |L^T e|^2 = e^T information e.
  Eigen::LLT<Matrix6d> llt(information);
  if (llt.info() != Eigen::Success) return Matrix6d::Identity();
  return llt.matrixL().transpose();
}

// One robust solve of the active edges reachable from the anchor, from `blocks` in place;
// the anchor held fixed. Counts the solve, its iterations and costs into `stats`.
Status solve_once(std::vector<PoseBlock>& blocks, const std::vector<bool>& active, const std::vector<PoseGraphEdge>& edges,
                  const std::vector<Matrix6d>& sqrt_information, const std::vector<double>& level_sigma_rad, int anchor,
                  const PoseGraphConfig& config, PoseGraphResult& stats) {
  const std::vector<bool> in_component = reachable(blocks.size(), edges, active, anchor);
  ceres::AutoDiffManifold<Se3Functor, 7, 6> manifold;  // outlives the problem that uses it
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  std::size_t residual_blocks = 0;
  for (std::size_t e = 0; e < edges.size(); ++e) {
    if (!active[e] || !in_component[static_cast<std::size_t>(edges[e].from)]) continue;
    auto* cost = new ceres::AutoDiffCostFunction<EdgeCost, 6, 7, 7>(new EdgeCost(edges[e].T_from_to, sqrt_information[e]));
    problem.AddResidualBlock(cost, new ceres::CauchyLoss(config.cauchy_scale), blocks[static_cast<std::size_t>(edges[e].from)].data(),
                             blocks[static_cast<std::size_t>(edges[e].to)].data());
    ++residual_blocks;
  }
  if (residual_blocks == 0) return {};
  for (std::size_t n = 0; n < blocks.size() && n < level_sigma_rad.size(); ++n) {
    if (!(level_sigma_rad[n] > 0.0) || !problem.HasParameterBlock(blocks[n].data())) continue;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<LevelCost, 2, 7>(new LevelCost(level_sigma_rad[n])), nullptr, blocks[n].data());
  }
  for (auto& block : blocks) {
    if (problem.HasParameterBlock(block.data())) problem.SetManifold(block.data(), &manifold);
  }
  problem.SetParameterBlockConstant(blocks[static_cast<std::size_t>(anchor)].data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ? ceres::SPARSE_NORMAL_CHOLESKY
                                                                                                     : ceres::DENSE_QR;
  options.max_num_iterations = config.max_iterations;
  options.function_tolerance = 1e-12;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-12;
  options.logging_type = ceres::SILENT;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable()) return make_error(Errc::invalid_data, "pose graph: Ceres failed: " + summary.message);
  if (stats.solves == 0) stats.initial_cost = summary.initial_cost;
  stats.final_cost = summary.final_cost;
  stats.iterations += static_cast<int>(summary.iterations.size());
  ++stats.solves;
  stats.report = summary.BriefReport();
  return {};
}

// A start for the solver: from the anchor outwards along the edges, the `prefer`red ones
// first (a 0-1 breadth-first search), each node placed by chaining its edge's transform;
// nodes not reached keep their pose in `current`.
std::vector<Pose> chained_start(const std::vector<Pose>& current, const std::vector<PoseGraphEdge>& edges, const std::vector<bool>& prefer,
                                int anchor) {
  const std::size_t nodes = current.size();
  std::vector<std::vector<std::size_t>> incident(nodes);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    incident[static_cast<std::size_t>(edges[e].from)].push_back(e);
    incident[static_cast<std::size_t>(edges[e].to)].push_back(e);
  }
  std::vector<Pose> start = current;
  std::vector<bool> placed(nodes, false);
  std::deque<std::size_t> queue{static_cast<std::size_t>(anchor)};
  std::vector<int> cost(nodes, std::numeric_limits<int>::max());
  cost[static_cast<std::size_t>(anchor)] = 0;
  while (!queue.empty()) {
    const std::size_t n = queue.front();
    queue.pop_front();
    if (placed[n]) continue;
    placed[n] = true;
    for (std::size_t e : incident[n]) {
      const PoseGraphEdge& E = edges[e];
      const bool forward = static_cast<std::size_t>(E.from) == n;
      const std::size_t m = static_cast<std::size_t>(forward ? E.to : E.from);
      const int c = cost[n] + (prefer[e] ? 0 : 1);
      if (placed[m] || c >= cost[m]) continue;
      cost[m] = c;
      start[m] = forward ? start[n] * E.T_from_to : start[n] * E.T_from_to.inverse();
      if (prefer[e]) queue.push_front(m);
      else queue.push_back(m);
    }
  }
  return start;
}

}  // namespace

Matrix6d floored_information(const Matrix6d& information, const PoseGraphConfig& config) {
  Matrix6d floor = Matrix6d::Zero();
  const double sr = deg_to_rad(config.floor_rotation_deg), st = config.floor_translation_m;
  floor.diagonal() << sr * sr, sr * sr, sr * sr, st * st, st * st, st * st;
  // Cov = information^-1 + floor, computed as (I + information * floor)^-1 * information so that
  // a singular information (a fully degenerate direction) stays finite.
  const Matrix6d A = Matrix6d::Identity() + information * floor;
  Matrix6d out = A.fullPivLu().solve(information);
  return 0.5 * (out + out.transpose());
}

EdgeResidual edge_residual(const Pose& T_world_from, const Pose& T_world_to, const PoseGraphEdge& edge, const Matrix6d& information) {
  const Pose E = (T_world_from.inverse() * T_world_to) * edge.T_from_to.inverse();
  const Eigen::AngleAxisd aa(E.linear());
  Eigen::Matrix<double, 6, 1> e;
  e << aa.angle() * aa.axis(), E.translation();
  EdgeResidual r;
  r.rotation_deg = rad_to_deg(aa.angle());
  r.translation_mm = E.translation().norm() * 1e3;
  r.chi2 = e.dot(information * e);
  return r;
}

Result<PoseGraphResult> optimise_pose_graph(const std::vector<Pose>& initial_T_world_node, const std::vector<PoseGraphEdge>& edges,
                                            int anchor, const PoseGraphConfig& config, const std::vector<double>& level_sigma_rad) {
  const std::size_t nodes = initial_T_world_node.size();
  if (anchor < 0 || static_cast<std::size_t>(anchor) >= nodes) {
    return make_error(Errc::invalid_argument, "pose graph: anchor node " + std::to_string(anchor) + " out of range");
  }
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const auto& E = edges[e];
    if (E.from < 0 || E.to < 0 || static_cast<std::size_t>(E.from) >= nodes || static_cast<std::size_t>(E.to) >= nodes || E.from == E.to) {
      return make_error(Errc::invalid_argument, "pose graph: edge " + std::to_string(e) + " joins nodes " + std::to_string(E.from) +
                                                    " and " + std::to_string(E.to) + " of " + std::to_string(nodes));
    }
    if (!E.information.allFinite() || !E.T_from_to.matrix().allFinite()) {
      return make_error(Errc::invalid_argument, "pose graph: edge " + std::to_string(E.from) + "-" + std::to_string(E.to) + " is not finite");
    }
  }
  std::vector<Matrix6d> information(edges.size()), sqrt_information(edges.size());
  for (std::size_t e = 0; e < edges.size(); ++e) {
    information[e] = floored_information(edges[e].information, config);
    sqrt_information[e] = upper_sqrt(information[e]);
  }

  // One hypothesis: the robust solve from a start, then the contradicted edges dropped one
  // at a time, worst first.
  struct Hypothesis {
    std::vector<PoseBlock> blocks;
    std::vector<bool> active;
    PoseGraphResult stats;
    double robust_cost = 0.0;  // over every edge, dropped ones included
  };
  auto solve_from = [&](const std::vector<Pose>& start) -> Result<Hypothesis> {
    Hypothesis h;
    h.blocks.resize(nodes);
    for (std::size_t n = 0; n < nodes; ++n) h.blocks[n] = to_block(start[n]);
    h.active.assign(edges.size(), true);
    const std::vector<PoseBlock>& blocks = h.blocks;
    std::vector<bool>& active = h.active;

    const auto solve = [&] { return solve_once(h.blocks, h.active, edges, sqrt_information, level_sigma_rad, anchor, config, h.stats); };

    auto residual_of = [&](std::size_t e) {
      return edge_residual(from_block(blocks[static_cast<std::size_t>(edges[e].from)]), from_block(blocks[static_cast<std::size_t>(edges[e].to)]),
                           edges[e], information[e]);
    };

    if (Status st = solve(); !st) return st.error();
    for (int drop = 0; config.drop_outliers && drop < config.max_drops; ++drop) {
      // The worst contradicted edge whose removal keeps every node attached.
      const std::vector<bool> before = reachable(nodes, edges, active, anchor);
      std::vector<std::pair<double, std::size_t>> candidates;
      for (std::size_t e = 0; e < edges.size(); ++e) {
        if (!active[e]) continue;
        const EdgeResidual r = residual_of(e);
        if (r.chi2 > config.drop_chi2 &&
            (r.rotation_deg > config.drop_min_rotation_deg || r.translation_mm > 1e3 * config.drop_min_translation_m)) {
          candidates.emplace_back(r.chi2, e);
        }
      }
      std::sort(candidates.rbegin(), candidates.rend());
      bool dropped = false;
      for (const auto& [chi2, e] : candidates) {
        active[e] = false;
        if (reachable(nodes, edges, active, anchor) == before) {
          dropped = true;
          break;
        }
        active[e] = true;  // a bridge: nothing else constrains its node
      }
      if (!dropped) break;
      if (Status st = solve(); !st) return st.error();
    }
    // The robust cost of every edge at the solution (Cauchy: c^2 log(1 + chi2 / c^2)).
    const double c2 = config.cauchy_scale * config.cauchy_scale;
    for (std::size_t e = 0; e < edges.size(); ++e) h.robust_cost += c2 * std::log1p(residual_of(e).chi2 / c2);
    return h;
  };

  // A robust solve stays in the basin of its start: when the start hangs a group of nodes on
  // a wrong edge, the many right edges to that group look like the outliers and are dropped.
  // So the edges a solution dropped get their chance: a start chained along them first, a
  // second solve, and the solution of the lower total robust cost wins.
  auto best = solve_from(initial_T_world_node);
  if (!best) return std::move(best).error();
  int solves = best->stats.solves, iterations = best->stats.iterations;
  for (int round = 0; round < config.max_hypotheses; ++round) {
    std::vector<bool> prefer(edges.size(), false);
    bool any = false;
    for (std::size_t e = 0; e < edges.size(); ++e) {
      prefer[e] = !best->active[e];
      any = any || prefer[e];
    }
    if (!any) break;
    std::vector<Pose> current(nodes);
    for (std::size_t n = 0; n < nodes; ++n) current[n] = from_block(best->blocks[n]);
    auto other = solve_from(chained_start(current, edges, prefer, anchor));
    if (!other) return std::move(other).error();
    solves += other->stats.solves;
    iterations += other->stats.iterations;
    if (!(other->robust_cost < best->robust_cost - 1e-9)) break;
    best = std::move(other);
  }
  PoseGraphResult result = std::move(best->stats);
  result.solves = solves;  // every hypothesis tried
  result.iterations = iterations;
  result.T_world_node.resize(nodes);
  for (std::size_t n = 0; n < nodes; ++n) result.T_world_node[n] = from_block(best->blocks[n]);
  result.residuals.resize(edges.size());
  for (std::size_t e = 0; e < edges.size(); ++e) {
    result.residuals[e] = edge_residual(result.T_world_node[static_cast<std::size_t>(edges[e].from)],
                                        result.T_world_node[static_cast<std::size_t>(edges[e].to)], edges[e], information[e]);
    result.residuals[e].kept = best->active[e];
  }
  result.connected = reachable(nodes, edges, best->active, anchor);
  return result;
}

}  // namespace tlsbim::reg

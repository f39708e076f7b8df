#include "tlsbim/registration/register_session.hpp"

#include <malloc.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <utility>

#include "parallel.hpp"
#include "tlsbim/registration/voxel_grid.hpp"

namespace tlsbim::reg {
namespace {

struct Work {
  ScanPyramid pyramid;
  RangeImage view;
  bool loaded = false;
  bool registered = false;
  Pose T_world = Pose::Identity();
};

// Points of a square grid of `step` within a disc of `radius` (the translation hypotheses).
std::size_t disc_points(double radius, double step) {
  if (!(step > 0.0)) return 1;
  const int n = static_cast<int>(std::floor(radius / step + 1e-9));
  std::size_t count = 0;
  for (int x = -n; x <= n; ++x) {
    for (int y = -n; y <= n; ++y) count += (x * x + y * y) * step * step <= radius * radius + 1e-9 ? 1 : 0;
  }
  return count;
}

class Registrar {
 public:
  Registrar(const std::vector<StationInput>& stations, const RegistrationConfig& config) : in_(stations), config_(config) {
    work_.resize(stations.size());
    out_.stations.resize(stations.size());
    for (std::size_t k = 0; k < stations.size(); ++k) {
      out_.stations[k].index = stations[k].index;
      out_.stations[k].name = stations[k].name;
      out_.stations[k].T_world_scan_prior = stations[k].T_world_scan_prior;
    }
    config_.icp.threads = config.threads;
  }

  // Loads and prepares station k; false (with the reason recorded) when it cannot be used.
  bool prepare(std::size_t k, const ScanLoader& load) {
    StationResult& s = out_.stations[k];
    auto cloud = load(k);
    if (!cloud) {
      s.reason = cloud.error().message;
      return false;
    }
    s.points = cloud->size();
    if (cloud->empty()) {
      s.reason = s.name + ": the scan is empty";
      return false;
    }
    const auto t0 = std::chrono::steady_clock::now();
    auto pyramid = build_pyramid(*cloud, config_.icp);
    spdlog::debug("registration: {}: pyramid in {:.3f} s", s.name, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (!pyramid) {
      s.reason = s.name + ": " + pyramid.error().message;
      return false;
    }
    work_[k].pyramid = std::move(pyramid.value());
    work_[k].view = make_range_image(work_[k].pyramid.finest().points(), config_.overlap.range_image_step_deg);
    work_[k].loaded = true;
    return true;
  }

  void set_anchor(std::size_t k) {
    work_[k].registered = true;
    work_[k].T_world = orthonormalised(in_[k].T_world_scan_prior);
    out_.anchor = static_cast<int>(k);
  }
  bool has_anchor() const { return out_.anchor >= 0; }

  // Registers station j against registered neighbours, from its prior carried along the
  // path from the registered station nearest in driving order: first the standard search
  // (yaw hypotheses, the gate of one leg), and where that fails, a wide search sized by the
  // odometry's expected error over the legs the prediction spans.
  bool add_station(std::size_t j) {
    std::size_t k = j;
    std::size_t best_gap = work_.size() + 1;
    for (std::size_t i = 0; i < work_.size(); ++i) {
      if (!work_[i].registered || i == j) continue;
      const std::size_t gap = i < j ? j - i : i - j;
      if (gap < best_gap || (gap == best_gap && i < j)) {
        best_gap = gap;
        k = i;
      }
    }
    if (k == j) return false;
    const Pose T_pred = orthonormalised(work_[k].T_world * orthonormalised(in_[k].T_world_scan_prior).inverse() *
                                        orthonormalised(in_[j].T_world_scan_prior));
    std::vector<std::pair<double, std::size_t>> candidates;
    for (std::size_t i = 0; i < work_.size(); ++i) {
      if (!work_[i].registered || i == j) continue;
      const double d = (work_[i].T_world.translation() - T_pred.translation()).norm();
      if (d <= config_.overlap.max_pair_distance_m) candidates.emplace_back(d, i);
    }
    // The station the prediction came from first (its relative prior is the most reliable),
    // then the nearest others.
    std::sort(candidates.begin(), candidates.end(), [k](const auto& a, const auto& b) {
      return (a.second == k) != (b.second == k) ? a.second == k : a < b;
    });
    if (candidates.size() > config_.max_candidates) candidates.resize(config_.max_candidates);
    if (candidates.empty()) {
      out_.stations[j].reason = "no registered station within " + std::to_string(config_.overlap.max_pair_distance_m) + " m";
      return false;
    }
    IcpConfig icp = config_.icp;
    icp.yaw_search_deg = config_.yaw_search_deg;
    icp.yaw_search_step_deg = config_.yaw_search_step_deg;
    icp.gate_m = config_.new_station_gate_m;
    icp.gate_rel = config_.new_station_gate_rel;
    // The wide search: heading and position hypotheses over wide_search_sigmas of the error
    // the odometry may have accumulated from station k to j, and a gate as wide.
    const PriorUncertainty u = prior_uncertainty(k, j);
    const double n_sigma = config_.wide_search_sigmas;
    IcpConfig wide = icp;
    wide.yaw_search_deg = std::max(config_.yaw_search_deg, std::min(180.0, n_sigma * rad_to_deg(u.yaw_rad)));
    wide.translation_search_step_m = config_.wide_search_step_m;
    wide.translation_search_m = std::min(n_sigma * u.translation_m, config_.wide_search_max_m);
    const std::size_t yaws = 2 * static_cast<std::size_t>(wide.yaw_search_deg / std::max(wide.yaw_search_step_deg, 1e-3)) + 1;
    while (wide.translation_search_m > 0.0 &&
           yaws * disc_points(wide.translation_search_m, wide.translation_search_step_m) > config_.wide_search_max_hypotheses) {
      wide.translation_search_m = std::max(0.0, wide.translation_search_m - 0.5 * wide.translation_search_step_m);
    }
    wide.gate_m = config_.new_station_gate_m + n_sigma * u.translation_m;
    // The station the prediction came from, standard then wide (the pair most likely to
    // overlap well, e.g. a prior off by more than one leg's gate); then the others, standard,
    // then wide. A weak pair's match is tried only after the strong pair's wide search.
    std::vector<std::pair<std::size_t, bool>> attempts = {{candidates[0].second, false}};
    if (config_.wide_search_candidates > 0) attempts.emplace_back(candidates[0].second, true);
    for (std::size_t c = 1; c < candidates.size(); ++c) attempts.emplace_back(candidates[c].second, false);
    for (std::size_t c = 1; c < std::min(candidates.size(), config_.wide_search_candidates); ++c) attempts.emplace_back(candidates[c].second, true);
    std::string standard_reason, wide_reason;
    bool tried = false, attempted_first = false;
    for (const auto& [i, widened] : attempts) {
      // The same pair from the same prediction gives the same answer: a second chance
      // retries only what changed.
      if (!attempted_.insert({i, j, k, widened ? 1u : 0u}).second) continue;
      tried = true;
      attempted_first = attempted_first || i == candidates[0].second;
      if (widened) {
        spdlog::debug("registration: {} against {}: wide search, prior over {} legs ({:.1f} m): +-{:.0f} deg, {:.2f} m", in_[j].name,
                      in_[i].name, u.legs, u.path_m, wide.yaw_search_deg, wide.translation_search_m);
      }
      OverlapEdge edge = try_pair(i, j, work_[i].T_world.inverse() * T_pred, widened ? wide : icp, 0);
      if (edge.accepted) {
        work_[j].registered = true;
        work_[j].T_world = orthonormalised(work_[i].T_world * edge.icp.T_target_source);
        accept(edge);
        return true;
      }
      std::string& reason = widened ? wide_reason : standard_reason;
      if (reason.empty()) reason = "against " + out_.stations[i].name + ": " + edge.reason;
      reject(edge);
    }
    // A second chance that did not retry the pair from the prediction's station keeps the
    // reason the first attempt gave.
    if (tried && (attempted_first || out_.stations[j].reason.empty())) {
      out_.stations[j].reason = "overlaps no registered station (" + (standard_reason.empty() ? wide_reason : standard_reason) +
                                (standard_reason.empty() || wide_reason.empty() ? "" : "; wide search " + wide_reason) + ")";
    }
    return false;
  }

  // Every other pair of registered stations whose scans overlap at the current poses.
  std::vector<std::pair<std::size_t, std::size_t>> loop_candidates() const {
    std::vector<std::pair<std::size_t, std::size_t>> pairs;
    for (std::size_t i = 0; i < work_.size(); ++i) {
      for (std::size_t j = i + 1; j < work_.size(); ++j) {
        if (!work_[i].registered || !work_[j].registered || tried_.count({i, j}) > 0) continue;
        if ((work_[i].T_world.translation() - work_[j].T_world.translation()).norm() > config_.overlap.max_pair_distance_m) continue;
        const Pose T_ij = work_[i].T_world.inverse() * work_[j].T_world;
        const std::size_t level = std::min<std::size_t>(config_.loop_first_level, work_[i].pyramid.levels.size() - 1);
        const double distance = 2.0 * work_[i].pyramid.levels[level].voxel_size;
        const double ov = std::max(predicted_overlap(work_[i].pyramid.levels[level].tree, work_[j].pyramid.levels[level].tree.points(), T_ij, distance),
                                   predicted_overlap(work_[j].pyramid.levels[level].tree, work_[i].pyramid.levels[level].tree.points(), T_ij.inverse(), distance));
        if (ov >= config_.overlap.min_predicted_overlap) pairs.emplace_back(i, j);
      }
    }
    return pairs;
  }

  // Registers those pairs from the current poses; each becomes an edge or a rejection.
  void close_loops(const std::vector<std::pair<std::size_t, std::size_t>>& pairs, ProgressReporter& progress) {
    IcpConfig icp = config_.icp;
    icp.gate_m = config_.loop_gate_m;
    icp.gate_rel = config_.loop_gate_rel;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const auto [i, j] = pairs[p];
      OverlapEdge edge = try_pair(i, j, work_[i].T_world.inverse() * work_[j].T_world, icp, config_.loop_first_level);
      if (edge.accepted) {
        accept(edge);
      } else {
        reject(edge);
      }
      progress.advance();
    }
  }

  Status optimise() {
    std::vector<Pose> initial(work_.size());
    for (std::size_t k = 0; k < work_.size(); ++k) initial[k] = work_[k].registered ? work_[k].T_world : in_[k].T_world_scan_prior;
    std::vector<PoseGraphEdge> edges;
    for (const OverlapEdge& e : accepted_) {
      edges.push_back({e.from, e.to, e.icp.T_target_source, e.icp.information});
    }
    if (out_.anchor < 0) return {};
    auto graph = optimise_pose_graph(initial, edges, out_.anchor, config_.graph);
    if (!graph) return graph.error();
    out_.graph = std::move(graph.value());
    for (std::size_t e = 0; e < accepted_.size(); ++e) {
      EdgeResult r;
      r.from = in_[static_cast<std::size_t>(accepted_[e].from)].index;
      r.to = in_[static_cast<std::size_t>(accepted_[e].to)].index;
      r.edge = accepted_[e];
      r.edge.from = r.from;
      r.edge.to = r.to;
      r.residual = out_.graph.residuals[e];
      if (!r.residual.kept) {
        spdlog::info("registration: edge {}-{} dropped: residual {:.3f} deg, {:.1f} mm contradicts the other edges", r.from, r.to,
                     r.residual.rotation_deg, r.residual.translation_mm);
      }
      out_.edges.push_back(std::move(r));
    }
    for (std::size_t k = 0; k < work_.size(); ++k) {
      StationResult& s = out_.stations[k];
      if (!work_[k].registered) continue;
      if (out_.graph.connected[k]) {
        s.registered = true;
        s.T_world_scan = out_.graph.T_world_node[k];
      } else {
        s.reason = s.name + ": every edge to it was dropped as inconsistent with the rest";
      }
    }
    out_.anchor = in_[static_cast<std::size_t>(out_.anchor)].index;
    return {};
  }

  SessionRegistration take() { return std::move(out_); }
  StationResult& station(std::size_t k) { return out_.stations[k]; }
  bool loaded(std::size_t k) const { return work_[k].loaded; }
  bool registered(std::size_t k) const { return work_[k].registered; }

 private:
  OverlapEdge try_pair(std::size_t i, std::size_t j, const Pose& T_guess, const IcpConfig& icp, std::size_t first_level) {
    tried_.insert({std::min(i, j), std::max(i, j)});
    OverlapEdge edge;
    edge.from = static_cast<int>(i);
    edge.to = static_cast<int>(j);
    auto result = align(work_[i].pyramid, work_[j].pyramid, T_guess, icp, first_level);
    if (!result) {
      edge.reason = result.error().message;
      return edge;
    }
    edge.icp = std::move(result.value());
    // Free space both ways, on the middle level's points.
    const std::size_t level = std::min<std::size_t>(1, work_[i].pyramid.levels.size() - 1);
    const OverlapConfig& o = config_.overlap;
    const FreeSpaceCheck a = check_free_space(work_[i].view, work_[j].pyramid.levels[level].tree.points(), edge.icp.T_target_source,
                                              o.free_space_tolerance_m, o.free_space_tolerance_rel);
    const FreeSpaceCheck b = check_free_space(work_[j].view, work_[i].pyramid.levels[level].tree.points(),
                                              edge.icp.T_target_source.inverse(), o.free_space_tolerance_m, o.free_space_tolerance_rel);
    edge.free_space_violation = std::max(a.ratio(), b.ratio());
    judge_edge(edge, o);
    spdlog::debug("registration: pair {}-{}: {} after {} iterations, overlap {:.3f}, rmse {:.2f} mm, inliers {}, free-space {:.3f}, "
                  "condition {:.2e}{}{}",
                  in_[i].index, in_[j].index, edge.accepted ? "accepted" : "rejected", edge.icp.iterations, edge.icp.overlap,
                  edge.icp.rmse * 1e3, edge.icp.inliers, edge.free_space_violation, edge.icp.condition, edge.accepted ? "" : ": ",
                  edge.reason);
    return edge;
  }

  struct PriorUncertainty {
    double yaw_rad = 0.0;        // heading, one sigma
    double translation_m = 0.0;  // position, one sigma (both horizontal axes together)
    double path_m = 0.0;
    int legs = 0;
  };

  // The expected error of station j's prior relative to station k's: the legs between them
  // in driving order (from the priors), each with its own errors (RegistrationConfig::
  // odometry_*), independent from leg to leg.
  PriorUncertainty prior_uncertainty(std::size_t k, std::size_t j) const {
    PriorUncertainty u;
    const double rel = config_.odometry_distance_pct / 100.0;
    const double yaw_per_m = deg_to_rad(config_.odometry_yaw_deg_per_m);
    const Eigen::Vector3d p_j = in_[j].T_world_scan_prior.translation();
    double var_yaw = 0.0, var_t = 0.0;
    for (std::size_t a = std::min(k, j); a < std::max(k, j); ++a) {
      const Eigen::Vector3d p0 = in_[a].T_world_scan_prior.translation(), p1 = in_[a + 1].T_world_scan_prior.translation();
      const double d = (p1 - p0).head<2>().norm();
      // The leg's own heading error bends it (d * yaw / 2, either way round); it also turns
      // the path beyond it, from its end nearer j on.
      const double lever = std::min((p_j - p0).head<2>().norm(), (p_j - p1).head<2>().norm());
      const double yaw = yaw_per_m * d;
      var_yaw += yaw * yaw;
      var_t += 2.0 * (rel * d) * (rel * d) + (0.5 * d * yaw) * (0.5 * d * yaw) + (yaw * lever) * (yaw * lever);
      u.path_m += d;
      ++u.legs;
    }
    u.yaw_rad = std::sqrt(var_yaw);
    u.translation_m = std::sqrt(var_t);
    return u;
  }

  void accept(const OverlapEdge& edge) { accepted_.push_back(edge); }
  void reject(OverlapEdge edge) {
    edge.from = in_[static_cast<std::size_t>(edge.from)].index;
    edge.to = in_[static_cast<std::size_t>(edge.to)].index;
    out_.rejected.push_back(std::move(edge));
  }

  const std::vector<StationInput>& in_;
  RegistrationConfig config_;
  std::vector<Work> work_;
  std::vector<OverlapEdge> accepted_;  // node positions, not station indices
  std::set<std::pair<std::size_t, std::size_t>> tried_;
  std::set<std::array<std::size_t, 4>> attempted_;  // (target, source, prediction from, wide) of new-station attempts
  SessionRegistration out_;
};

}  // namespace

void keep_large_blocks_in_heap() {
  ::mallopt(M_MMAP_THRESHOLD, 32 << 20);
  ::mallopt(M_TRIM_THRESHOLD, 1 << 30);
  ::mallopt(M_TOP_PAD, 256 << 20);
}

ScanLoader make_caching_loader(ScanLoader inner, std::size_t budget_bytes) {
  struct Cache {
    ScanLoader inner;
    std::size_t budget;
    std::size_t used = 0;
    std::map<std::size_t, std::shared_ptr<const PointCloud>> clouds;
    std::mutex mutex;
  };
  auto cache = std::make_shared<Cache>();
  cache->inner = std::move(inner);
  cache->budget = budget_bytes;
  return [cache](std::size_t k) -> Result<PointCloud> {
    {
      std::lock_guard lock(cache->mutex);
      if (auto it = cache->clouds.find(k); it != cache->clouds.end()) return *it->second;
    }
    auto cloud = cache->inner(k);
    if (!cloud) return cloud;
    const std::size_t bytes = cloud->size() * (sizeof(Eigen::Vector3f) + sizeof(float));
    std::lock_guard lock(cache->mutex);
    if (cache->used + bytes <= cache->budget) {
      cache->clouds[k] = std::make_shared<const PointCloud>(*cloud);
      cache->used += bytes;
    }
    return cloud;
  };
}

std::size_t SessionRegistration::registered_count() const {
  return static_cast<std::size_t>(std::count_if(stations.begin(), stations.end(), [](const StationResult& s) { return s.registered; }));
}

Result<SessionRegistration> register_stations(const std::vector<StationInput>& stations, const ScanLoader& load,
                                              const RegistrationConfig& config, const ProgressOptions& progress_options) {
  const auto t0 = std::chrono::steady_clock::now();
  if (stations.empty()) return make_error(Errc::invalid_argument, "registration: no stations");
  if (!load) return make_error(Errc::invalid_argument, "registration: no scan loader");
  const std::size_t n = stations.size();
  Registrar registrar(stations, config);
  ProgressOptions options = progress_options;
  options.unit = "stations";
  {
    ProgressReporter progress("station 1/" + std::to_string(n), n, options);
    for (std::size_t k = 0; k < n; ++k) {
      progress.set_label("station " + std::to_string(k + 1) + "/" + std::to_string(n));
      const auto ts = std::chrono::steady_clock::now();
      if (registrar.prepare(k, load)) {
        const auto tp = std::chrono::steady_clock::now();
        if (!registrar.has_anchor()) {
          registrar.set_anchor(k);
        } else {
          registrar.add_station(k);
        }
        spdlog::debug("registration: {} prepared in {:.3f} s, registered in {:.3f} s", stations[k].name,
                      std::chrono::duration<double>(tp - ts).count(),
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count());
      }
      progress.advance();
    }
    progress.finish();
  }
  // A second chance for stations whose neighbours were registered only after them.
  for (bool progressed = true; progressed;) {
    progressed = false;
    for (std::size_t k = 0; k < n; ++k) {
      if (registrar.loaded(k) && !registrar.registered(k) && registrar.add_station(k)) {
        registrar.station(k).reason.clear();
        progressed = true;
      }
    }
  }
  const auto t_loops = std::chrono::steady_clock::now();
  {
    options.unit = "pairs";
    const auto pairs = registrar.loop_candidates();
    ProgressReporter progress("overlap graph", pairs.size(), options);
    registrar.close_loops(pairs, progress);
    progress.finish();
  }
  const auto t_graph = std::chrono::steady_clock::now();
  if (Status s = registrar.optimise(); !s) return s.error();
  spdlog::debug("registration: loop closures {:.3f} s, pose graph {:.3f} s", std::chrono::duration<double>(t_graph - t_loops).count(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t_graph).count());
  SessionRegistration out = registrar.take();
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

Result<PointCloud> merge_registered(const SessionRegistration& registration, const ScanLoader& load, double voxel_size,
                                    const ProgressOptions& progress_options, int threads) {
  std::size_t total = 0, count = 0;
  for (const StationResult& s : registration.stations) {
    if (s.registered) {
      total += s.points;
      ++count;
    }
  }
  PointCloud world;
  world.points.resize(total);
  world.intensity.resize(total);
  ProgressOptions options = progress_options;
  options.unit = "scans";
  ProgressReporter progress("merging", count, options);
  std::size_t at = 0;
  for (std::size_t k = 0; k < registration.stations.size(); ++k) {
    const StationResult& s = registration.stations[k];
    if (!s.registered) continue;
    auto cloud = load(k);
    if (!cloud) return std::move(cloud).error();
    if (at + cloud->size() > total) return make_error(Errc::invalid_data, s.name + ": the scan changed size since it was registered");
    const Eigen::Matrix3f R = s.T_world_scan.linear().cast<float>();
    const Eigen::Vector3f t = s.T_world_scan.translation().cast<float>();
    const bool has_intensity = cloud->intensity.size() == cloud->size();
    const PointCloud& c = *cloud;
    detail::parallel_for(c.size(), threads, [&](std::size_t begin, std::size_t end, std::size_t) {
      for (std::size_t i = begin; i < end; ++i) {
        world.points[at + i] = R * c.points[i] + t;
        world.intensity[at + i] = has_intensity ? c.intensity[i] : 0.0f;
      }
    }, 65536);
    at += c.size();
    progress.advance();
  }
  progress.finish();
  world.points.resize(at);
  world.intensity.resize(at);
  return voxel_downsample(world, voxel_size, threads);
}

}  // namespace tlsbim::reg

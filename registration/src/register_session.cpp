#include "tlsbim/registration/register_session.hpp"

#include <malloc.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <thread>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <set>
#include <string>
#include <utility>

#include "parallel.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/registration/voxel_grid.hpp"

namespace tlsbim::reg {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string format(const char* fmt, double a, double b = 0.0, double c = 0.0, double d = 0.0) {
  char buf[320];
  std::snprintf(buf, sizeof buf, fmt, a, b, c, d);
  return buf;
}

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

// The prior of a scan's levelled frame: the odometry's heading and position, no roll or pitch
// (the odometry knows the floor is level; the head's own tilt is in R_level_scan).
Pose level_prior(const Pose& T_world_scan_prior) {
  const Pose T = orthonormalised(T_world_scan_prior);
  Pose out = Pose::Identity();
  out.linear() = Eigen::AngleAxisd(yaw_of(T), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  out.translation() = T.translation();
  return out;
}

Pose rotation_pose(const Eigen::Matrix3d& R) {
  Pose T = Pose::Identity();
  T.linear() = R;
  return T;
}

// The ICP level nearest in voxel size to `voxel`.
std::size_t level_near(const ScanPyramid& p, double voxel) {
  std::size_t best = 0;
  for (std::size_t l = 1; l < p.levels.size(); ++l) {
    if (std::abs(std::log(p.levels[l].voxel_size / voxel)) < std::abs(std::log(p.levels[best].voxel_size / voxel))) best = l;
  }
  return best;
}

enum class Search { standard, wide, global, loop, check };
const char* search_name(Search s) {
  switch (s) {
    case Search::standard: return "icp";
    case Search::wide: return "wide";
    case Search::global: return "global";
    case Search::loop: return "loop";
    case Search::check: return "check";
  }
  return "icp";
}

struct Work {
  bool usable = false;
  KeptScan kept;
  std::vector<Eigen::Vector3f> mixed_level;  // until the range image is made
  ScanPyramid pyramid;
  RangeImage view;
  Pose T_prior = Pose::Identity();  // levelled frame, from the odometry
  std::optional<GlobalFeatures> features;
  std::string features_error;
  Pose T_group = Pose::Identity();  // levelled frame in its group's frame
};

class Registrar {
 public:
  Registrar(const std::vector<StationInput>& stations, const RegistrationConfig& config) : in_(stations), config_(config) {
    // Scans are conditioned several at once: each gets its share of the threads, so that the
    // workers times their own threads stay within the session's (2 x 2 on 2 cores before).
    // Thread counts the caller set for conditioning are theirs.
    const int workers = std::max(1, std::min(resolve_threads(config.threads), static_cast<int>(stations.size())));
    condition_threads_ = std::max(1, resolve_threads(config.threads) / workers);
    if (config_.conditioning.mixed_pixels.threads == 0) config_.conditioning.mixed_pixels.threads = condition_threads_;
    if (config_.conditioning.statistics.threads == 0) config_.conditioning.statistics.threads = condition_threads_;
    work_.resize(stations.size());
    statistics_.resize(stations.size());
    parent_.resize(stations.size());
    std::iota(parent_.begin(), parent_.end(), 0);
    out_.stations.resize(stations.size());
    for (std::size_t k = 0; k < stations.size(); ++k) {
      out_.stations[k].index = stations[k].index;
      out_.stations[k].name = stations[k].name;
      out_.stations[k].T_world_scan_prior = stations[k].T_world_scan_prior;
      work_[k].T_prior = level_prior(stations[k].T_world_scan_prior);
    }
  }

  // Pass 1: loads, conditions and measures station k; keeps its points on a fine grid.
  void condition(std::size_t k, const ScanLoader& load, double keep_voxel) {
    StationResult& s = out_.stations[k];
    auto cloud = load(k);
    if (!cloud) {
      s.reason = cloud.error().message;
      return;
    }
    s.points = cloud->size();
    auto conditioned = condition_scan(*cloud, in_[k].inclination, config_.conditioning, s.name);
    if (!conditioned) {
      s.reason = conditioned.error().message;
      return;
    }
    ConditionedScan& c = conditioned.value();
    ScanReport& r = s.scan;
    r.input_points = c.input_points;
    r.non_finite = c.non_finite;
    r.near_range = c.near_range;
    r.mixed_pixels = c.mixed_pixels;
    r.kept_points = c.cloud_level.size();
    r.level_source = c.level_source;
    r.tilt_deg = c.tilt_deg;
    r.level_disagreement_deg = c.level_disagreement_deg;
    r.median_range_m = c.statistics.median_range_m;
    r.range_noise_mm = 1e3 * c.statistics.range_noise_at(c.statistics.median_range_m);
    r.angular_step_deg = rad_to_deg(c.statistics.angular_step_rad);
    r.notes = c.notes;
    s.R_level_scan = c.R_level_scan;
    statistics_[k] = c.statistics;
    auto kept = voxel_downsample_weighted(c.cloud_level, nullptr, keep_voxel, work_[k].kept.counts, condition_threads_);
    if (!kept) {
      s.reason = s.name + ": " + kept.error().message;
      return;
    }
    work_[k].kept.cloud_level = std::move(kept).value();
    work_[k].kept.voxel_m = keep_voxel;
    work_[k].mixed_level = std::move(c.mixed_level);
    work_[k].usable = true;
  }

  const std::vector<SurfaceStatistics>& statistics() const { return statistics_; }

  void set_thresholds(const DataThresholds& t) {
    thresholds_ = t;
    icp_ = t.icp;
    icp_.threads = config_.threads;
    icp_.normals.threads = config_.threads;
    overlap_ = t.overlap;
  }

  // Pass 2: the ICP pyramid and the range image of station k.
  void prepare(std::size_t k) {
    if (!work_[k].usable) return;
    StationResult& s = out_.stations[k];
    auto pyramid = build_pyramid(work_[k].kept.cloud_level, icp_);
    if (!pyramid) {
      s.reason = s.name + ": " + pyramid.error().message;
      work_[k].usable = false;
      return;
    }
    work_[k].pyramid = std::move(pyramid.value());
    // What the scanner saw: its surfaces, and the mixed pixels in front of the far ones.
    std::vector<Eigen::Vector3f> seen = work_[k].kept.cloud_level.points;
    seen.insert(seen.end(), work_[k].mixed_level.begin(), work_[k].mixed_level.end());
    work_[k].mixed_level = {};
    work_[k].view = make_range_image(seen, overlap_.range_image_step_deg);
  }

  // Inliers an edge needs, from the scans' size: 1 % of a typical finest level, 150..500.
  void scale_min_inliers() {
    std::vector<std::size_t> sizes;
    for (const auto& w : work_) {
      if (w.usable) sizes.push_back(w.pyramid.finest().size());
    }
    if (sizes.empty()) return;
    std::nth_element(sizes.begin(), sizes.begin() + static_cast<std::ptrdiff_t>(sizes.size() / 2), sizes.end());
    const auto typical = static_cast<double>(sizes[sizes.size() / 2]);
    overlap_.min_inliers = std::min(overlap_.min_inliers, static_cast<std::size_t>(std::clamp(0.01 * typical, 150.0, 500.0)));
  }

  // Are the priors odometry at all? All identical (identity, say) carry no relative motion.
  void check_priors() {
    std::vector<std::size_t> usable = usable_order();
    informative_priors_ = true;
    if (usable.size() < 2) return;
    bool all_same = true;
    for (std::size_t k : usable) {
      const Pose& a = work_[usable.front()].T_prior;
      const Pose& b = work_[k].T_prior;
      if ((a.translation() - b.translation()).norm() > 1e-3 || rotation_angle_between(a, b) > deg_to_rad(0.01)) all_same = false;
    }
    if (all_same) {
      informative_priors_ = false;
      out_.notes.push_back("every station has the same prior pose: the session carries no odometry; stations are placed by a global "
                           "feature match and kept only where that match is verified");
    }
  }

  std::vector<std::size_t> usable_order() const {
    std::vector<std::size_t> order;
    for (std::size_t k = 0; k < work_.size(); ++k) {
      if (work_[k].usable) order.push_back(k);
    }
    return order;
  }

  // Each station in driving order against the group of the one before it: its prior carried
  // from the group's station nearest in driving order (the odometry is trusted over the legs
  // between them only), tried against that station and the group's stations nearest to the
  // prediction; a search sized by the odometry's error model where that fails, then a global
  // feature match. A station none of these place starts a group of its own.
  void chain(ProgressReporter& progress) {
    const std::vector<std::size_t> order = usable_order();
    for (std::size_t pos = 1; pos < order.size(); ++pos) {
      const std::size_t j = order[pos];
      progress.set_label("station " + std::to_string(pos + 1) + "/" + std::to_string(order.size()));
      if (!place_in_group(j, find(order[pos - 1]))) spdlog::debug("registration: {} starts a group of its own", in_[j].name);
      progress.advance();
    }
  }

  // Joins groups until no pair of them links: for every two groups their station pairs
  // closest in driving order (the shortest odometry between them), then closest by prior.
  void join_groups() {
    for (bool progressed = true; progressed;) {
      progressed = false;
      std::map<std::size_t, std::vector<std::size_t>> groups;
      for (std::size_t k : usable_order()) groups[find(k)].push_back(k);
      if (groups.size() <= 1) return;
      std::vector<std::vector<std::size_t>> list;
      for (auto& [root, members] : groups) list.push_back(members);
      std::sort(list.begin(), list.end(), [](const auto& a, const auto& b) { return a.size() != b.size() ? a.size() > b.size() : a[0] < b[0]; });
      for (std::size_t ga = 0; ga < list.size() && !progressed; ++ga) {
        for (std::size_t gb = ga + 1; gb < list.size() && !progressed; ++gb) {
          // Each pair's guess two ways: its own two priors (the odometry of the legs between
          // them), and the two groups' consensus frames (stations whose priors went astray do
          // not mislead it); pairs near by either, closest in driving order first.
          const Pose W_a = consensus_frame(find(list[ga][0])), W_b = consensus_frame(find(list[gb][0]));
          std::vector<std::tuple<std::size_t, double, std::size_t, std::size_t>> pairs;  // legs, distance, a, b
          for (std::size_t a : list[ga]) {
            for (std::size_t b : list[gb]) {
              const double d_priors = (work_[a].T_prior.translation() - work_[b].T_prior.translation()).norm();
              const double d_groups = (W_a * work_[a].T_group.translation() - W_b * work_[b].T_group.translation()).norm();
              const double d = std::min(d_priors, d_groups);
              if (informative_priors_ && d > overlap_.max_pair_distance_m) continue;
              pairs.emplace_back(a < b ? b - a : a - b, d, a, b);
            }
          }
          std::sort(pairs.begin(), pairs.end());
          if (pairs.size() > config_.join_candidates) pairs.resize(config_.join_candidates);
          for (std::size_t p = 0; p < pairs.size() && !progressed; ++p) {
            const auto [legs, d, a, b] = pairs[p];
            std::vector<Search> searches;
            if (informative_priors_) searches = {Search::standard, Search::wide};
            const Pose T_guess = work_[a].T_prior.inverse() * work_[b].T_prior;
            const Pose T_guess_groups = orthonormalised(work_[a].T_group.inverse() * W_a.inverse() * W_b * work_[b].T_group);
            if (informative_priors_ && differ(T_guess, T_guess_groups) && link(a, b, T_guess_groups, searches)) {
              spdlog::debug("registration: groups of {} and {} joined through {}-{} (consensus frames)", in_[list[ga][0]].name,
                            in_[list[gb][0]].name, in_[a].index, in_[b].index);
              progressed = true;
              break;
            }
            // A feature match only for the two pairs the odometry links best: it is the costly search.
            if (config_.global_search && p < 2) searches.push_back(Search::global);
            if (link(a, b, T_guess, searches)) {
              spdlog::debug("registration: groups of {} and {} joined through {}-{}", in_[list[ga][0]].name, in_[list[gb][0]].name,
                            in_[a].index, in_[b].index);
              progressed = true;
            }
          }
        }
      }
    }
  }

  // The anchor: the first station (driving order) of the largest group.
  void choose_anchor() {
    std::map<std::size_t, std::size_t> size;
    for (std::size_t k : usable_order()) ++size[find(k)];
    std::size_t best_root = 0, best_size = 0;
    for (std::size_t k : usable_order()) {
      const std::size_t r = find(k);
      if (size[r] > best_size) {
        best_size = size[r];
        best_root = r;
      }
    }
    if (best_size == 0) return;
    for (std::size_t k : usable_order()) {
      if (find(k) == best_root) {
        anchor_ = static_cast<int>(k);
        break;
      }
    }
    // The group's frame becomes the world: the anchor's levelled prior.
    const Pose X = work_[static_cast<std::size_t>(anchor_)].T_prior * work_[static_cast<std::size_t>(anchor_)].T_group.inverse();
    for (std::size_t k : usable_order()) {
      if (find(k) == best_root) work_[k].T_group = orthonormalised(X * work_[k].T_group);
    }
    std::map<std::size_t, std::vector<int>> others;
    for (std::size_t k : usable_order()) {
      if (find(k) != best_root) others[find(k)].push_back(in_[k].index);
    }
    for (const auto& [root, members] : others) {
      std::string list;
      for (int m : members) list += (list.empty() ? "" : ", ") + std::to_string(m);
      const std::string why = members.size() > 1 ? "registered among stations " + list + " but no verified link to the anchor's group"
                                                 : "overlaps no station of the anchor's group";
      for (std::size_t k : usable_order()) {
        if (find(k) == root && out_.stations[k].reason.empty()) {
          out_.stations[k].reason = why + (first_failure_.count(k) ? " (" + first_failure_[k] + ")" : "");
        }
      }
      if (members.size() > 1) out_.notes.push_back("stations " + list + " form a group of their own: " + why);
    }
  }

  bool in_anchor_group(std::size_t k) const { return anchor_ >= 0 && work_[k].usable && find(k) == find(static_cast<std::size_t>(anchor_)); }

  // The share of one scan of pair i-j that the other would see at T_ij (the larger of the
  // two ways), on a coarse level of their pyramids.
  double pair_overlap(std::size_t i, std::size_t j, const Pose& T_ij) const {
    const std::size_t l = std::min<std::size_t>({config_.loop_first_level, work_[i].pyramid.levels.size() - 1, work_[j].pyramid.levels.size() - 1});
    const auto& a = work_[i].pyramid.levels[l];
    const auto& b = work_[j].pyramid.levels[l];
    const double distance = 2.0 * a.voxel_size;
    return std::max(predicted_overlap(a.tree, a.normals, b.tree.points(), b.normals, T_ij, distance, icp_.min_normal_cos),
                    predicted_overlap(b.tree, b.normals, a.tree.points(), a.normals, T_ij.inverse(), distance, icp_.min_normal_cos));
  }

  // Pairs of the anchor's group that the current poses predict to overlap and that were not
  // tried from these poses: the loop closures, best predicted first, a few per station.
  std::vector<std::pair<std::size_t, std::size_t>> loop_candidates() const {
    std::vector<std::pair<double, std::pair<std::size_t, std::size_t>>> scored;
    for (std::size_t i = 0; i < work_.size(); ++i) {
      if (!in_anchor_group(i)) continue;
      for (std::size_t j = i + 1; j < work_.size(); ++j) {
        if (!in_anchor_group(j) || edge_between_.count({i, j}) > 0 || loop_tried_.count({i, j}) > 0) continue;
        const Pose T_ij = work_[i].T_group.inverse() * work_[j].T_group;
        if (T_ij.translation().norm() > overlap_.max_pair_distance_m) continue;
        const double ov = pair_overlap(i, j, T_ij);
        if (ov >= overlap_.min_predicted_overlap) scored.push_back({ov, {i, j}});
      }
    }
    std::sort(scored.rbegin(), scored.rend());
    std::vector<std::size_t> per_station(work_.size(), 0);
    for (const auto& e : accepted_) {
      ++per_station[static_cast<std::size_t>(e.from)];
      ++per_station[static_cast<std::size_t>(e.to)];
    }
    std::vector<std::pair<std::size_t, std::size_t>> pairs;
    for (const auto& [ov, ij] : scored) {
      if (per_station[ij.first] >= config_.max_loop_edges_per_station || per_station[ij.second] >= config_.max_loop_edges_per_station) continue;
      ++per_station[ij.first];
      ++per_station[ij.second];
      pairs.push_back(ij);
    }
    return pairs;
  }

  void close_loops(const std::vector<std::pair<std::size_t, std::size_t>>& pairs, ProgressReporter& progress) {
    for (const auto& [i, j] : pairs) {
      const Pose T_ij = work_[i].T_group.inverse() * work_[j].T_group;
      OverlapEdge edge = attempt(i, j, T_ij, Search::loop);
      if (edge.accepted) accept(edge);
      else reject(std::move(edge));
      progress.advance();
    }
  }

  Status optimise() {
    if (anchor_ < 0) return {};
    std::vector<Pose> initial(work_.size());
    for (std::size_t k = 0; k < work_.size(); ++k) initial[k] = work_[k].T_group;
    std::vector<PoseGraphEdge> edges;
    std::vector<std::size_t> used;
    for (std::size_t e = 0; e < accepted_.size(); ++e) {
      if (!in_anchor_group(static_cast<std::size_t>(accepted_[e].from))) continue;
      edges.push_back({accepted_[e].from, accepted_[e].to, accepted_[e].icp.T_target_source, accepted_[e].icp.information});
      used.push_back(e);
    }
    std::vector<double> level_sigma(work_.size(), 0.0);
    const bool level_helps = config_.compensator_sigma_deg > 0.0 && thresholds_.graph.floor_rotation_deg >= 3.0 * config_.compensator_sigma_deg;
    for (std::size_t k = 0; k < work_.size(); ++k) {
      if (level_helps && out_.stations[k].scan.level_source == LevelSource::inclinometer) {
        level_sigma[k] = deg_to_rad(config_.compensator_sigma_deg);
      }
    }
    auto graph = optimise_pose_graph(initial, edges, anchor_, thresholds_.graph, level_sigma);
    if (!graph) return graph.error();
    out_.graph = std::move(graph.value());
    kept_edges_.clear();
    dropped_edges_.clear();
    for (std::size_t e = 0; e < used.size(); ++e) {
      const OverlapEdge& edge = accepted_[used[e]];
      EdgeResult r;
      r.from = in_[static_cast<std::size_t>(edge.from)].index;
      r.to = in_[static_cast<std::size_t>(edge.to)].index;
      r.edge = edge;
      r.edge.from = r.from;
      r.edge.to = r.to;
      r.residual = out_.graph.residuals[e];
      if (!r.residual.kept) {
        spdlog::info("registration: edge {}-{} dropped: residual {:.3f} deg, {:.1f} mm contradicts the other edges", r.from, r.to,
                     r.residual.rotation_deg, r.residual.translation_mm);
        dropped_edges_.push_back({edge, r.residual});
      } else {
        kept_edges_.push_back(edge);
      }
      out_.edges.push_back(std::move(r));
    }
    for (std::size_t k = 0; k < work_.size(); ++k) {
      if (!in_anchor_group(k)) continue;
      StationResult& s = out_.stations[k];
      if (out_.graph.connected[k]) {
        s.placed = true;
        s.T_world_scan = orthonormalised(out_.graph.T_world_node[k] * rotation_pose(s.R_level_scan));
      } else {
        s.reason = s.name + ": every edge to it was dropped as inconsistent with the rest";
      }
    }
    return {};
  }

  using Adjacency = std::vector<std::vector<std::pair<std::size_t, std::size_t>>>;  // per node: (neighbour, kept edge)

  // The kept edges that verify, per node. Doubtful edges (too much of one scan in the other's
  // free space to be sure) verify nothing: `doubtful_worst` gets the worst of them per node.
  Adjacency verifying_adjacency(std::vector<double>& doubtful_worst) const {
    Adjacency adjacent(work_.size());
    for (std::size_t e = 0; e < kept_edges_.size(); ++e) {
      const auto a = static_cast<std::size_t>(kept_edges_[e].from), b = static_cast<std::size_t>(kept_edges_[e].to);
      if (kept_edges_[e].free_space_violation > overlap_.doubtful_free_space_violation) {
        doubtful_worst[a] = std::max(doubtful_worst[a], kept_edges_[e].free_space_violation);
        doubtful_worst[b] = std::max(doubtful_worst[b], kept_edges_[e].free_space_violation);
        continue;
      }
      adjacent[a].push_back({b, e});
      adjacent[b].push_back({a, e});
    }
    return adjacent;
  }

  // Per kept edge: whether it is a bridge, its removal cutting the anchor's side from the rest
  // (Tarjan's low-link, iterative).
  std::vector<bool> bridges(const Adjacency& adjacent, std::size_t root) const {
    const std::size_t n = adjacent.size();
    std::vector<int> disc(n, -1), low(n, 0);
    std::vector<bool> bridge(kept_edges_.size(), false);
    int time = 0;
    struct Frame {
      std::size_t node, via_edge, next;
    };
    std::vector<Frame> stack{{root, SIZE_MAX, 0}};
    disc[root] = low[root] = time++;
    while (!stack.empty()) {
      Frame& f = stack.back();
      if (f.next < adjacent[f.node].size()) {
        const auto [m, e] = adjacent[f.node][f.next++];
        if (e == f.via_edge) continue;
        if (disc[m] < 0) {
          disc[m] = low[m] = time++;
          stack.push_back({m, e, 0});
        } else {
          low[f.node] = std::min(low[f.node], disc[m]);
        }
      } else {
        const Frame done = f;
        stack.pop_back();
        if (!stack.empty()) {
          low[stack.back().node] = std::min(low[stack.back().node], low[done.node]);
          if (low[done.node] > disc[stack.back().node]) bridge[done.via_edge] = true;
        }
      }
    }
    return bridge;
  }

  // The nodes reached from `root` through kept edges other than `skip`.
  static std::vector<bool> reach(const Adjacency& adjacent, std::size_t root, std::size_t skip) {
    std::vector<bool> seen(adjacent.size(), false);
    std::vector<std::size_t> open{root};
    seen[root] = true;
    while (!open.empty()) {
      const std::size_t k = open.back();
      open.pop_back();
      for (const auto& [m, via] : adjacent[k]) {
        if (via == skip || seen[m]) continue;
        seen[m] = true;
        open.push_back(m);
      }
    }
    return seen;
  }

  // The dropped edge that joins the two sides of a bridge, if any: `near` the anchor's side of
  // it, `all` what the anchor reaches through kept edges.
  const std::pair<OverlapEdge, EdgeResidual>* dropped_across(const std::vector<bool>& all, const std::vector<bool>& near) const {
    for (const auto& dropped : dropped_edges_) {
      const auto a = static_cast<std::size_t>(dropped.first.from), b = static_cast<std::size_t>(dropped.first.to);
      if (all[a] && all[b] && near[a] != near[b]) return &dropped;
    }
    return nullptr;
  }

  // A station is verified when a cycle of edges ties it to the anchor; one that hangs on a
  // bridge (an edge whose removal cuts it off) only when the bridge's match is unique.
  void verify() {
    if (anchor_ < 0) return;
    const std::size_t n = work_.size();
    std::vector<double> doubtful_worst(n, 0.0);
    const Adjacency adjacent = verifying_adjacency(doubtful_worst);
    const auto root = static_cast<std::size_t>(anchor_);
    const std::vector<bool> bridge = bridges(adjacent, root);
    const std::vector<bool> reached = reach(adjacent, root, SIZE_MAX);
    // Walk out from the anchor: through a non-bridge edge the status carries over; through a
    // bridge only when its match is unique.
    std::vector<int> status(n, -1);  // -1 unseen, 1 verified, 0 unverified
    std::vector<std::string> how(n), why(n);
    // Past a unique bridge: the station just beyond it, whose cycles the others share.
    std::vector<std::size_t> beyond(n, SIZE_MAX);
    status[root] = 1;
    how[root] = "the anchor (world frame)";
    std::vector<std::size_t> open{root};
    while (!open.empty()) {
      const std::size_t k = open.back();
      open.pop_back();
      for (const auto& [m, e] : adjacent[k]) {
        if (status[m] >= 0) continue;
        if (!bridge[e]) {
          status[m] = status[k];
          beyond[m] = beyond[k];
          if (status[k] == 1) {
            how[m] = beyond[k] == SIZE_MAX ? "in a cycle of edges with the anchor"
                                           : "in a cycle of edges with station " + std::to_string(in_[beyond[k]].index) + ", which " + how[beyond[k]];
          }
          why[m] = why[k];
        } else if (status[k] == 1) {
          std::string reason;
          const bool unique = !contradicted_bridge(e, adjacent, root, reached, reason) && unique_match(kept_edges_[e], reason);
          status[m] = unique ? 1 : 0;
          beyond[m] = m;
          how[m] = unique ? "hangs on one edge (to station " + std::to_string(in_[k].index) + "), whose match is unique" : "";
          why[m] = unique ? "" : "unverified: hangs on one edge (" + std::to_string(in_[k].index) + "-" + std::to_string(in_[m].index) + ") and " + reason;
        } else {
          status[m] = 0;
          why[m] = why[k];
        }
        open.push_back(m);
      }
    }
    for (std::size_t k = 0; k < n; ++k) {
      StationResult& s = out_.stations[k];
      if (!s.placed) continue;
      if (status[k] == 1) {
        s.registered = true;
        s.verification = how[k];
        s.reason.clear();
      } else {
        s.registered = false;
        if (!why[k].empty()) {
          s.reason = why[k];
        } else {
          // The component's worst doubtful edge names why it is not tied in.
          double worst = doubtful_worst[k];
          for (std::size_t m = 0; m < n; ++m) {
            if (status[m] == status[k] && status[k] < 0) worst = std::max(worst, doubtful_worst[m]);
          }
          s.reason = worst > 0.0 ? format("unverified: tied to the anchor's stations only by doubtful pairs (up to %.1f %% of one scan in the "
                                          "other's free space; %.0f %% verifies nothing)",
                                          100.0 * worst, 100.0 * overlap_.doubtful_free_space_violation)
                                 : "unverified: not reached from the anchor through kept edges";
        }
      }
    }
    out_.anchor = in_[root].index;
  }

  SessionRegistration take() {
    for (std::size_t k = 0; k < work_.size(); ++k) out_.kept.push_back(std::move(work_[k].kept));
    return std::move(out_);
  }
  bool usable(std::size_t k) const { return work_[k].usable; }
  const StationResult& station(std::size_t k) const { return out_.stations[k]; }

 private:
  std::size_t find(std::size_t k) const {
    while (parent_[k] != k) k = parent_[k];
    return k;
  }

  // Places station j in group `root` (see chain()); true when an edge to one of its stations
  // is accepted and the join is consistent.
  bool place_in_group(std::size_t j, std::size_t root) {
    std::size_t k = j;
    std::size_t best_gap = work_.size() + 1;
    for (std::size_t i = 0; i < work_.size(); ++i) {
      if (!work_[i].usable || i == j || find(i) != root) continue;
      const std::size_t gap = i < j ? j - i : i - j;
      if (gap < best_gap || (gap == best_gap && i < j)) {
        best_gap = gap;
        k = i;
      }
    }
    if (k == j) return false;
    const Pose T_pred = orthonormalised(work_[k].T_group * work_[k].T_prior.inverse() * work_[j].T_prior);
    std::vector<std::pair<double, std::size_t>> candidates;
    for (std::size_t i = 0; i < work_.size(); ++i) {
      if (!work_[i].usable || i == j || find(i) != root) continue;
      const double d = (work_[i].T_group.translation() - T_pred.translation()).norm();
      if (!informative_priors_ || d <= overlap_.max_pair_distance_m) candidates.emplace_back(d, i);
    }
    // The station the prediction came from (its relative prior is the most reliable) and the
    // nearest others; of those, the one the prediction says sees most of j first: the
    // prediction holds the odometry from k whichever station j is matched against, and a
    // pair that shares a room pins j where one that meets through a doorway lets it slide (a
    // weak match accepted first would seed every later edge to j near its error). Without
    // priors that say anything, the prediction's station first.
    std::sort(candidates.begin(), candidates.end(), [k](const auto& a, const auto& b) {
      return (a.second == k) != (b.second == k) ? a.second == k : a < b;
    });
    if (candidates.size() > config_.max_candidates) candidates.resize(config_.max_candidates);
    if (candidates.empty()) return false;
    if (informative_priors_) {
      std::vector<std::pair<double, std::size_t>> by_overlap;
      for (const auto& [d, i] : candidates) by_overlap.emplace_back(-pair_overlap(i, j, work_[i].T_group.inverse() * T_pred), i);
      std::stable_sort(by_overlap.begin(), by_overlap.end());
      candidates = std::move(by_overlap);
    }
    // The prediction's station standard then wide (the pair most likely to overlap well), then
    // the others standard, then wide; a weak pair's match is tried only after the strong pair's
    // wide search. A global match last, against the prediction's station and the nearest other.
    std::vector<std::pair<std::size_t, Search>> attempts;
    if (informative_priors_) {
      attempts = {{candidates[0].second, Search::standard}, {candidates[0].second, Search::wide}};
      for (std::size_t c = 1; c < candidates.size(); ++c) attempts.emplace_back(candidates[c].second, Search::standard);
      for (std::size_t c = 1; c < std::min<std::size_t>(candidates.size(), 2); ++c) attempts.emplace_back(candidates[c].second, Search::wide);
    }
    for (const auto& [i, search] : attempts) {
      // The guess in i's frame, the odometry carried over the legs from k.
      if (link(i, j, work_[i].T_group.inverse() * T_pred, {search}, k)) return true;
    }
    // Where k's own prior went astray (a localisation that failed there), the group's
    // consensus frame predicts j better than the legs from k: its nearest station, standard then wide.
    const Pose T_pred_group = orthonormalised(consensus_frame(root).inverse() * work_[j].T_prior);
    if (informative_priors_ && differ(T_pred, T_pred_group)) {
      std::size_t nearest = SIZE_MAX;
      double nearest_d = overlap_.max_pair_distance_m;
      for (std::size_t i = 0; i < work_.size(); ++i) {
        if (!work_[i].usable || i == j || find(i) != root) continue;
        const double d = (work_[i].T_group.translation() - T_pred_group.translation()).norm();
        if (d <= nearest_d) {
          nearest_d = d;
          nearest = i;
        }
      }
      if (nearest != SIZE_MAX && link(nearest, j, work_[nearest].T_group.inverse() * T_pred_group, {Search::standard, Search::wide}, k)) {
        return true;
      }
    }
    if (config_.global_search) {
      for (std::size_t c = 0; c < std::min<std::size_t>(candidates.size(), 2); ++c) {
        if (link(candidates[c].second, j, work_[candidates[c].second].T_group.inverse() * T_pred, {Search::global}, k)) return true;
      }
    }
    return false;
  }

  // The map from group `root`'s frame into the priors' world that most of its stations agree
  // on (each member's T_prior T_group^-1, voted for by the members it puts within 0.3 m and
  // 3 deg of their own priors): stations whose priors went astray do not place the group.
  Pose consensus_frame(std::size_t root) const {
    std::vector<std::size_t> members;
    for (std::size_t k = 0; k < work_.size(); ++k) {
      if (work_[k].usable && find(k) == root) members.push_back(k);
    }
    Pose best = Pose::Identity();
    std::size_t best_votes = 0;
    for (std::size_t a : members) {
      const Pose W = orthonormalised(work_[a].T_prior * work_[a].T_group.inverse());
      std::size_t votes = 0;
      for (std::size_t b : members) votes += differ(W * work_[b].T_group, work_[b].T_prior) ? 0u : 1u;
      if (votes > best_votes) {
        best_votes = votes;
        best = W;
      }
    }
    return best;
  }

  // Two predictions of one pose farther apart than an ICP from either would bridge.
  static bool differ(const Pose& a, const Pose& b) {
    return (a.translation() - b.translation()).norm() > 0.3 || rotation_angle_between(a, b) > deg_to_rad(3.0);
  }

  // Tries i-j from T_guess with the given searches in turn; on success (and when the join is
  // consistent with the rest of both groups) joins their groups. `via`: the station whose
  // odometry the guess came from (the error model spans the legs between it and j).
  bool link(std::size_t i, std::size_t j, const Pose& T_guess, const std::vector<Search>& searches, std::size_t via = SIZE_MAX) {
    if (find(i) == find(j)) return false;
    const std::size_t from = via == SIZE_MAX ? i : via;
    for (const Search s : searches) {
      OverlapEdge edge = s == Search::global ? attempt_global(i, j, T_guess, from) : attempt(i, j, T_guess, s, SIZE_MAX, from);
      if (edge.accepted) {
        std::string conflict;
        if (!consistent_join(i, j, edge.icp.T_target_source, conflict)) {
          spdlog::debug("registration: pair {}-{} ({}) not joined: {}", in_[i].index, in_[j].index, edge.method, conflict);
          edge.accepted = false;
          edge.reason = conflict;
        } else {
          join(i, j, edge.icp.T_target_source);
          accept(edge);
          return true;
        }
      }
      if (!edge.reason.empty()) {
        const std::size_t later = std::max(i, j);
        if (!first_failure_.count(later)) first_failure_[later] = "against " + in_[std::min(i, j)].name + ": " + edge.reason;
        reject(std::move(edge));
      }
    }
    return false;
  }

  // Whether joining j's group to i's through T_ij keeps every pair of their stations that would
  // then see each other free of contradictions (the free-space test): two near-identical rooms
  // laid on each other pass between their own two stations, not between the corridor scans
  // beside them.
  bool consistent_join(std::size_t i, std::size_t j, const Pose& T_ij, std::string& conflict) const {
    const std::size_t ri = find(i), rj = find(j);
    const Pose X = work_[i].T_group * T_ij * work_[j].T_group.inverse();  // j's group frame into i's
    std::vector<std::pair<double, std::pair<std::size_t, std::size_t>>> pairs;
    for (std::size_t a = 0; a < work_.size(); ++a) {
      if (!work_[a].usable || find(a) != ri) continue;
      for (std::size_t b = 0; b < work_.size(); ++b) {
        if (!work_[b].usable || find(b) != rj || (a == i && b == j)) continue;
        const double d = (work_[a].T_group.translation() - (X * work_[b].T_group).translation()).norm();
        if (d < 15.0) pairs.push_back({d, {a, b}});
      }
    }
    std::sort(pairs.begin(), pairs.end());
    if (pairs.size() > 12) pairs.resize(12);
    const FreeSpaceTolerance tol = overlap_.tolerance();
    for (const auto& [d, ab] : pairs) {
      const auto [a, b] = ab;
      const Pose T_ab = work_[a].T_group.inverse() * X * work_[b].T_group;
      const std::size_t la = level_near(work_[a].pyramid, 0.12), lb = level_near(work_[b].pyramid, 0.12);
      const auto& A = work_[a].pyramid.levels[la];
      const auto& B = work_[b].pyramid.levels[lb];
      const FreeSpaceCheck ab_check = check_free_space(work_[a].view, B.tree.points(), &B.normals, T_ab, tol);
      const FreeSpaceCheck ba_check = check_free_space(work_[b].view, A.tree.points(), &A.normals, T_ab.inverse(), tol);
      const double ratio = std::max(ab_check.ratio(), ba_check.ratio());
      spdlog::trace("registration: join check {}-{}: {}/{} and {}/{}", in_[a].index, in_[b].index, ab_check.violations, ab_check.consistent,
                    ba_check.violations, ba_check.consistent);
      // Pairs no ICP aligned carry a looser limit than an edge: a join refused here is a gross
      // contradiction (two rooms laid on each other), not the residue of a weak pair's noise.
      const double limit = config_.join_violation_factor * overlap_.max_free_space_violation;
      // A contradiction is a mass of points, not a few dozen (a sparse scan's grazing floor).
      if (ratio > limit && std::max(ab_check.violations, ba_check.violations) >= 50) {
        conflict = format("joining puts stations %.0f and %.0f in each other's free space (%.1f %%, limit %.1f %%)", static_cast<double>(in_[a].index),
                          static_cast<double>(in_[b].index), 100.0 * ratio, 100.0 * limit);
        return false;
      }
    }
    return true;
  }

  // Group of j into the group of i, given T_ij.
  void join(std::size_t i, std::size_t j, const Pose& T_ij) {
    const std::size_t ri = find(i), rj = find(j);
    const Pose X = orthonormalised(work_[i].T_group * T_ij * work_[j].T_group.inverse());
    for (std::size_t k = 0; k < work_.size(); ++k) {
      if (work_[k].usable && find(k) == rj) work_[k].T_group = orthonormalised(X * work_[k].T_group);
    }
    parent_[rj] = ri;
  }

  struct Uncertainty {
    double yaw_rad = 0.0, translation_m = 0.0, path_m = 0.0;
    double along_m = 0.0;  // along the chord from i to j: the legs' distance errors and the heading errors' levers
    int legs = 0;
  };

  // The expected error of station j's prior relative to station i's: the legs between them
  // in driving order, each with its own errors, independent from leg to leg.
  Uncertainty prior_uncertainty(std::size_t i, std::size_t j) const {
    Uncertainty u;
    const double rel = config_.odometry_distance_pct / 100.0;
    const double yaw_per_m = deg_to_rad(config_.odometry_yaw_deg_per_m);
    const Eigen::Vector3d p_j = in_[j].T_world_scan_prior.translation();
    double var_yaw = 0.0, var_t = 0.0, var_along = 0.0;
    for (std::size_t a = std::min(i, j); a < std::max(i, j); ++a) {
      const Eigen::Vector3d p0 = in_[a].T_world_scan_prior.translation(), p1 = in_[a + 1].T_world_scan_prior.translation();
      const double d = (p1 - p0).head<2>().norm();
      const double lever = std::min((p_j - p0).head<2>().norm(), (p_j - p1).head<2>().norm());
      const double yaw = yaw_per_m * d;
      var_yaw += yaw * yaw;
      var_t += 2.0 * (rel * d) * (rel * d) + (0.5 * d * yaw) * (0.5 * d * yaw) + (yaw * lever) * (yaw * lever);
      var_along += (rel * d) * (rel * d) + (yaw * lever) * (yaw * lever);
      u.path_m += d;
      ++u.legs;
    }
    u.yaw_rad = std::sqrt(var_yaw);
    u.translation_m = std::sqrt(var_t);
    u.along_m = std::sqrt(var_along);
    return u;
  }

  // How far a placement of j relative to i lies from the odometry's, in sigmas of its error
  // model: along the chord between the two stations (the direction a corridor lets a match
  // slide, where a leg's error is only its distance error) and in yaw.
  double sigmas_from_prior(std::size_t i, std::size_t j, const Pose& T_target_source) const {
    const Pose T_odometry = work_[i].T_prior.inverse() * work_[j].T_prior;
    const Eigen::Vector2d chord = T_odometry.translation().head<2>();
    const Uncertainty u = prior_uncertainty(i, j);
    if (chord.norm() < 1e-3 || u.along_m <= 0.0 || u.yaw_rad <= 0.0) return 0.0;
    const double along = chord.normalized().dot((T_target_source.translation() - T_odometry.translation()).head<2>());
    const double yaw = wrap_angle(yaw_of(T_target_source) - yaw_of(T_odometry));
    return std::hypot(along / u.along_m, yaw / u.yaw_rad);
  }

  double wide_gate(std::size_t i, std::size_t j) const {
    return config_.new_station_gate_m + config_.wide_search_sigmas * prior_uncertainty(i, j).translation_m;
  }

  // `from`: the station the guess's odometry starts at (the legs from it to j are its error).
  IcpConfig search_config(std::size_t from, std::size_t j, Search s) const {
    IcpConfig icp = icp_;
    switch (s) {
      case Search::standard:
        icp.yaw_search_deg = config_.yaw_search_deg;
        icp.yaw_search_step_deg = config_.yaw_search_step_deg;
        icp.gate_m = config_.new_station_gate_m;
        icp.gate_rel = config_.new_station_gate_rel;
        break;
      case Search::wide: {
        const Uncertainty u = prior_uncertainty(from, j);
        const double n_sigma = config_.wide_search_sigmas;
        icp.yaw_search_step_deg = config_.yaw_search_step_deg;
        icp.yaw_search_deg = std::max(config_.yaw_search_deg, std::min(180.0, n_sigma * rad_to_deg(u.yaw_rad)));
        icp.translation_search_step_m = config_.wide_search_step_m;
        icp.translation_search_m = std::min(n_sigma * u.translation_m, config_.wide_search_max_m);
        const std::size_t yaws = 2 * static_cast<std::size_t>(icp.yaw_search_deg / std::max(icp.yaw_search_step_deg, 1e-3)) + 1;
        while (icp.translation_search_m > 0.0 &&
               yaws * disc_points(icp.translation_search_m, icp.translation_search_step_m) > config_.wide_search_max_hypotheses) {
          icp.translation_search_m = std::max(0.0, icp.translation_search_m - 0.5 * icp.translation_search_step_m);
        }
        icp.gate_m = wide_gate(from, j);
        icp.gate_rel = 0.0;
        break;
      }
      case Search::loop:
        icp.gate_m = config_.loop_gate_m;
        icp.gate_rel = config_.loop_gate_rel;
        break;
      case Search::global:
      case Search::check:
        break;
    }
    return icp;
  }

  // One ICP run of pair i-j from T_guess, judged (converged, overlap, RMSE, free space).
  OverlapEdge attempt(std::size_t i, std::size_t j, const Pose& T_guess, Search s, std::size_t first_level = SIZE_MAX,
                      std::size_t from = SIZE_MAX) {
    if (from == SIZE_MAX) from = i;
    OverlapEdge edge;
    edge.from = static_cast<int>(i);
    edge.to = static_cast<int>(j);
    edge.method = search_name(s);
    if (s == Search::loop) loop_tried_.insert({std::min(i, j), std::max(i, j)});
    if (s == Search::standard || s == Search::wide) {
      // The same pair from the same prediction and search gives the same answer.
      const auto memo = std::make_tuple(i, j, from, static_cast<int>(s));
      if (!attempted_.insert(memo).second) return edge;
    }
    const std::size_t level = first_level != SIZE_MAX ? first_level
                              : s == Search::loop ? std::min<std::size_t>(config_.loop_first_level, icp_.levels.size() - 1)
                                                  : 0;
    const IcpConfig icp = search_config(from, j, s);
    auto result = align(work_[i].pyramid, work_[j].pyramid, T_guess, icp, level);
    if (!result) {
      edge.reason = result.error().message;
      return edge;
    }
    edge.icp = std::move(result.value());
    judge(edge);
    return edge;
  }

  void judge(OverlapEdge& edge) const {
    const auto i = static_cast<std::size_t>(edge.from), j = static_cast<std::size_t>(edge.to);
    // Free space both ways, on the points of planar neighbourhoods at the level nearest 12 cm.
    const std::size_t li = level_near(work_[i].pyramid, 0.12), lj = level_near(work_[j].pyramid, 0.12);
    const auto& Li = work_[i].pyramid.levels[li];
    const auto& Lj = work_[j].pyramid.levels[lj];
    const FreeSpaceTolerance tol = overlap_.tolerance();
    const FreeSpaceCheck a = check_free_space(work_[i].view, Lj.tree.points(), &Lj.normals, edge.icp.T_target_source, tol);
    const FreeSpaceCheck b = check_free_space(work_[j].view, Li.tree.points(), &Li.normals, edge.icp.T_target_source.inverse(), tol);
    edge.free_space_violation = std::max(a.ratio(), b.ratio());
    edge.free_space_violations = a.violations + b.violations;
    judge_edge(edge, overlap_);
    spdlog::debug("registration: pair {}-{} ({}): {} after {} iterations, overlap {:.3f}, rmse {:.2f} mm, inliers {}, free-space {:.3f} "
                  "({}/{} and {}/{}), condition {:.2e}{}{}",
                  in_[i].index, in_[j].index, edge.method, edge.accepted ? "accepted" : "rejected", edge.icp.iterations, edge.icp.overlap,
                  edge.icp.rmse * 1e3, edge.icp.inliers, edge.free_space_violation, a.violations, a.consistent, b.violations, b.consistent,
                  edge.icp.condition, edge.accepted ? "" : ": ", edge.reason);
  }

  const GlobalFeatures* features(std::size_t k) {
    Work& w = work_[k];
    if (w.features) return &*w.features;
    if (!w.features_error.empty()) return nullptr;
    const std::size_t l = level_near(w.pyramid, 0.12);
    GlobalMatchConfig g = config_.global;
    g.threads = config_.threads;
    auto f = compute_global_features(w.pyramid.levels[l].tree.points(), w.pyramid.levels[l].normals, g);
    if (!f) {
      w.features_error = f.error().message;
      return nullptr;
    }
    w.features = std::move(f).value();
    return &*w.features;
  }

  // A feature match, each hypothesis refined by ICP and judged; gated by the odometry's error
  // model when the priors are odometry. Two distinct placements that fit about as well are
  // ambiguous (two near-identical rooms): neither is kept.
  OverlapEdge attempt_global(std::size_t i, std::size_t j, const Pose& T_guess, std::size_t from) {
    OverlapEdge failed;
    failed.from = static_cast<int>(i);
    failed.to = static_cast<int>(j);
    failed.method = "global";
    const auto memo = std::make_tuple(i, j, std::size_t{0}, static_cast<int>(Search::global));
    if (!attempted_.insert(memo).second) return failed;
    const GlobalFeatures* fi = features(i);
    const GlobalFeatures* fj = features(j);
    if (fi == nullptr || fj == nullptr) {
      failed.reason = "no global match: " + (fi == nullptr ? work_[i].features_error : work_[j].features_error);
      return failed;
    }
    GlobalMatchConfig g = config_.global;
    g.seed = derive_seed(config_.global.seed, i, j);
    const auto hypotheses = global_match(*fi, *fj, g);
    // The odometry's error model bounds where a feature match may put j: position and heading.
    const double gate = informative_priors_ ? wide_gate(from, j) : 0.0;
    const double yaw_gate = informative_priors_ ? std::max(deg_to_rad(config_.yaw_search_deg),
                                                           config_.wide_search_sigmas * prior_uncertainty(from, j).yaw_rad)
                                                : 10.0;
    std::vector<OverlapEdge> accepted;
    std::string first_reason;
    const std::size_t level = level_near(work_[i].pyramid, 0.12);
    for (const GlobalHypothesis& h : hypotheses) {
      IcpConfig icp = icp_;
      auto result = align(work_[i].pyramid, work_[j].pyramid, h.T_target_source, icp, level);
      if (!result) continue;
      OverlapEdge edge = failed;
      edge.reason.clear();
      edge.icp = std::move(result.value());
      judge(edge);
      const double moved = (edge.icp.T_target_source.translation() - T_guess.translation()).norm();
      const double turned = std::abs(wrap_angle(yaw_of(edge.icp.T_target_source) - yaw_of(T_guess)));
      if (edge.accepted && gate > 0.0 && (moved > gate || turned > yaw_gate)) {
        edge.accepted = false;
        edge.reason = format("global match %.2f m and %.0f deg from the odometry's guess, beyond its %.2f m and %.0f deg", moved,
                             rad_to_deg(turned), gate, rad_to_deg(yaw_gate));
      }
      if (edge.accepted) {
        accepted.push_back(edge);
      } else if (first_reason.empty()) {
        first_reason = edge.reason;
      }
    }
    if (accepted.empty()) {
      failed.reason = hypotheses.empty() ? "no global match: no consistent feature correspondences"
                                         : "no global match verified (" + first_reason + ")";
      return failed;
    }
    std::sort(accepted.begin(), accepted.end(), [](const OverlapEdge& a, const OverlapEdge& b) { return a.icp.inliers > b.icp.inliers; });
    const OverlapEdge& best = accepted.front();
    for (std::size_t k = 1; k < accepted.size(); ++k) {
      const OverlapEdge& other = accepted[k];
      const double dt = (other.icp.T_target_source.translation() - best.icp.T_target_source.translation()).norm();
      const double dr = rad_to_deg(rotation_angle_between(other.icp.T_target_source, best.icp.T_target_source));
      if ((dt > 0.1 || dr > 1.0) && static_cast<double>(other.icp.inliers) >= config_.uniqueness_score * static_cast<double>(best.icp.inliers)) {
        failed.reason = format("ambiguous global match: two placements %.2f m and %.1f deg apart fit about as well (%.0f and %.0f inliers)", dt, dr,
                               static_cast<double>(best.icp.inliers), static_cast<double>(other.icp.inliers));
        failed.icp = best.icp;
        return failed;
      }
    }
    return best;
  }

  // Whether an edge the pose graph dropped joins the two sides of bridge `e`: it and the bridge
  // disagree, and with no other tie between the sides nothing says which one is wrong (a
  // corridor slid along its axis at the bridge, the loop closure across it dropped as the odd
  // one out). The far side is then unverified, never merged on the bridge's word.
  bool contradicted_bridge(std::size_t e, const Adjacency& adjacent, std::size_t root, const std::vector<bool>& reached, std::string& reason) const {
    const auto* dropped = dropped_across(reached, reach(adjacent, root, e));
    if (dropped == nullptr) return false;
    const auto& [edge, residual] = *dropped;
    reason = format("the edge %.0f-%.0f, which the pose graph dropped, disagrees with it by %.1f mm and %.3f deg across the bridge: "
                    "either could be the wrong one",
                    static_cast<double>(in_[static_cast<std::size_t>(edge.from)].index), static_cast<double>(in_[static_cast<std::size_t>(edge.to)].index),
                    residual.translation_mm, residual.rotation_deg);
    return true;
  }

  // Whether the match of a bridge edge is the only one around: ICP restarted at offsets
  // along both horizontal axes and in yaw either comes back to it or fits clearly worse:
  // fewer inliers, or clearly more points in the other scan's free space. Inliers alone do
  // not decide: sliding along a corridor trades the points near one end for those near the
  // other, and only what the slide moves into seen-empty space (a cabinet, a pilaster) tells
  // the two apart.
  bool unique_match(const OverlapEdge& edge, std::string& reason) {
    const auto i = static_cast<std::size_t>(edge.from), j = static_cast<std::size_t>(edge.to);
    const double d = config_.uniqueness_offset_m, yaw = deg_to_rad(config_.uniqueness_yaw_deg);
    const Pose& T = edge.icp.T_target_source;
    const double same_m = std::max(0.03, 10.0 * thresholds_.pair_sigma_m);
    std::vector<Pose> starts;
    for (const Eigen::Vector2d& shift : {Eigen::Vector2d(d, 0), Eigen::Vector2d(-d, 0), Eigen::Vector2d(0, d), Eigen::Vector2d(0, -d)}) {
      Pose S = T;
      S.translation() += Eigen::Vector3d(shift.x(), shift.y(), 0.0);
      starts.push_back(S);
    }
    for (const double a : {yaw, -yaw}) {
      Pose S = T;
      S.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T.linear();
      starts.push_back(S);
    }
    const std::size_t level = level_near(work_[i].pyramid, 0.12);
    const double match_sigmas = informative_priors_ ? sigmas_from_prior(i, j, T) : 0.0;
    for (const Pose& S : starts) {
      OverlapEdge other = attempt(i, j, S, Search::check, level);
      if (!other.accepted) continue;
      const double dt = (other.icp.T_target_source.translation() - T.translation()).norm();
      const double dr = rad_to_deg(rotation_angle_between(other.icp.T_target_source, T));
      // A count of violations is Poisson-like: more than 3 sigma above the match's own, and at
      // least a handful, refutes the other placement.
      const double own = static_cast<double>(edge.free_space_violations);
      const bool refuted_by_free_space = edge.icp.condition > config_.uniqueness_min_condition &&
                                         static_cast<double>(other.free_space_violations) > own + 3.0 * std::sqrt(own + 1.0) + 5.0;
      // The odometry refutes a slide it could not have made: the match agrees with it, the
      // other placement lies several sigmas farther out (a corridor's slide along its axis is
      // exactly what the odometry measures best). With priors that are no odometry, it cannot.
      const double other_sigmas = informative_priors_ ? sigmas_from_prior(i, j, other.icp.T_target_source) : 0.0;
      const bool refuted_by_prior = informative_priors_ && match_sigmas <= config_.uniqueness_prior_sigmas &&
                                    other_sigmas >= match_sigmas + config_.uniqueness_prior_sigmas;
      spdlog::debug("registration: uniqueness of {}-{}: a restart settles {:.2f} m / {:.2f} deg away, {} inliers against {}, {} points in "
                    "free space against {}, {:.1f} sigmas from the odometry against {:.1f}",
                    in_[i].index, in_[j].index, dt, dr, other.icp.inliers, edge.icp.inliers, other.free_space_violations,
                    edge.free_space_violations, other_sigmas, match_sigmas);
      const bool refuted = refuted_by_free_space || refuted_by_prior;
      if ((dt > same_m || dr > 0.5) && !refuted &&
          static_cast<double>(other.icp.inliers) >= config_.uniqueness_score * static_cast<double>(edge.icp.inliers)) {
        reason = format("its match is ambiguous: ICP restarted nearby settles %.2f m and %.2f deg away with %.0f%% of the inliers", dt, dr,
                        100.0 * static_cast<double>(other.icp.inliers) / std::max<double>(1.0, static_cast<double>(edge.icp.inliers))) +
                 " and " + std::to_string(other.free_space_violations) + " points in free space (the match: " +
                 std::to_string(edge.free_space_violations) + ")";
        return false;
      }
    }
    return true;
  }

  void accept(const OverlapEdge& edge) {
    edge_between_.insert({static_cast<std::size_t>(std::min(edge.from, edge.to)), static_cast<std::size_t>(std::max(edge.from, edge.to))});
    accepted_.push_back(edge);
  }
  void reject(OverlapEdge edge) {
    edge.from = in_[static_cast<std::size_t>(edge.from)].index;
    edge.to = in_[static_cast<std::size_t>(edge.to)].index;
    out_.rejected.push_back(std::move(edge));
  }

  const std::vector<StationInput>& in_;
  RegistrationConfig config_;
  int condition_threads_ = 1;  // per scan while several are conditioned at once
  DataThresholds thresholds_;
  IcpConfig icp_;
  OverlapConfig overlap_;
  std::vector<Work> work_;
  std::vector<SurfaceStatistics> statistics_;
  std::vector<std::size_t> parent_;
  std::vector<OverlapEdge> accepted_;    // node positions, not station indices
  std::vector<OverlapEdge> kept_edges_;  // after the pose graph
  std::vector<std::pair<OverlapEdge, EdgeResidual>> dropped_edges_;  // by the pose graph, with their residuals
  std::set<std::pair<std::size_t, std::size_t>> edge_between_;  // pairs with an accepted edge
  std::set<std::pair<std::size_t, std::size_t>> loop_tried_;    // pairs tried from the current poses
  std::set<std::tuple<std::size_t, std::size_t, std::size_t, int>> attempted_;
  std::map<std::size_t, std::string> first_failure_;
  bool informative_priors_ = true;
  int anchor_ = -1;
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
std::size_t SessionRegistration::placed_count() const {
  return static_cast<std::size_t>(std::count_if(stations.begin(), stations.end(), [](const StationResult& s) { return s.placed; }));
}

Result<SessionRegistration> register_stations(const std::vector<StationInput>& stations, const ScanLoader& load,
                                              const RegistrationConfig& config, const ProgressOptions& progress_options) {
  const auto t0 = Clock::now();
  if (stations.empty()) return make_error(Errc::invalid_argument, "registration: no stations");
  if (!load) return make_error(Errc::invalid_argument, "registration: no scan loader");
  const std::size_t n = stations.size();
  Registrar registrar(stations, config);
  ProgressOptions options = progress_options;
  options.unit = "stations";
  // The points are kept on the merge grid (at most 1 cm) so that every scan is read once.
  const double keep_voxel = config.merge_voxel_m > 0.0 ? std::min(config.merge_voxel_m, 0.01) : 0.01;
  {
    ProgressReporter progress("reading 1/" + std::to_string(n), n, options);
    // Scans are read and conditioned on several workers at once (each mostly one thread).
    std::mutex progress_mutex;
    std::size_t done = 0;
    parallel_for_each_index(n, config.threads, [&](std::size_t k) {
      registrar.condition(k, load, keep_voxel);
      std::lock_guard lock(progress_mutex);
      progress.set_label("reading " + std::to_string(++done) + "/" + std::to_string(n));
      progress.advance();
    });
    progress.finish();
    for (std::size_t k = 0; k < n; ++k) {
      const StationResult& s = registrar.station(k);
      if (!s.reason.empty()) spdlog::warn("{}", s.reason);
      for (const auto& note : s.scan.notes) spdlog::warn("{}: {}", s.name, note);
    }
  }
  const auto t_conditioned = Clock::now();
  const SessionDataProfile data = summarise(registrar.statistics());
  DataThresholds thresholds;
  if (config.adapt_to_data && data.stations > 0) {
    thresholds = derive_thresholds(data, config.icp, config.overlap, config.graph);
  } else {
    thresholds.icp = config.icp;
    thresholds.overlap = config.overlap;
    thresholds.graph = config.graph;
    thresholds.merge_voxel_m = 0.01;
    thresholds.summary = "fixed thresholds (adapt_to_data off or nothing measured)";
  }
  spdlog::info("registration: {}", thresholds.summary);
  registrar.set_thresholds(thresholds);
  parallel_for_each_index(n, config.threads, [&](std::size_t k) { registrar.prepare(k); });
  registrar.scale_min_inliers();
  registrar.check_priors();
  const auto t_prepared = Clock::now();
  {
    ProgressReporter progress("station 1/" + std::to_string(n), n > 0 ? n - 1 : 0, options);
    registrar.chain(progress);
    progress.finish();
  }
  registrar.join_groups();
  registrar.choose_anchor();
  const auto t_loops = Clock::now();
  {
    options.unit = "pairs";
    const auto pairs = registrar.loop_candidates();
    ProgressReporter progress("overlap graph", pairs.size(), options);
    registrar.close_loops(pairs, progress);
    progress.finish();
  }
  const auto t_graph = Clock::now();
  if (Status s = registrar.optimise(); !s) return s.error();
  registrar.verify();
  spdlog::debug("registration: conditioning {:.2f} s, pyramids {:.2f} s, chain and groups {:.2f} s, loop closures {:.2f} s, graph and checks {:.2f} s",
                std::chrono::duration<double>(t_conditioned - t0).count(), std::chrono::duration<double>(t_prepared - t_conditioned).count(),
                std::chrono::duration<double>(t_loops - t_prepared).count(), std::chrono::duration<double>(t_graph - t_loops).count(),
                seconds_since(t_graph));
  SessionRegistration out = registrar.take();
  out.data = data;
  out.thresholds = thresholds;
  out.min_range_m = config.conditioning.min_range_m;
  out.seconds = seconds_since(t0);
  return out;
}

}  // namespace tlsbim::reg

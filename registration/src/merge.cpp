// merge_registered: every registered scan in the world frame on one voxel grid. Each scan is
// reduced on its own (in parallel) to the voxels it fills, as weighted centroids sorted by
// voxel key; the scans' sorted lists are then merged, so the cost grows with the points, not
// faster (one global sort of all points was a third of the stage on a 30-station site).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <queue>
#include <thread>

#include "parallel.hpp"
#include "tlsbim/registration/register_session.hpp"

namespace tlsbim::reg {
namespace {

struct VoxelSum {
  std::uint64_t key = 0;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  float intensity = 0.0f;
  std::uint32_t weight = 0;
};

Pose rotation_pose(const Eigen::Matrix3d& R) {
  Pose T = Pose::Identity();
  T.linear() = R;
  return T;
}

struct Source {
  std::size_t k = 0;
  const PointCloud* cloud = nullptr;
  const std::vector<std::uint32_t>* weights = nullptr;  // null: 1 each
  PointCloud loaded;
  Pose T_world_cloud = Pose::Identity();
};

}  // namespace

Result<PointCloud> merge_registered(const SessionRegistration& registration, const ScanLoader& load, double voxel_size,
                                    const ProgressOptions& progress_options, int threads) {
  if (!(voxel_size > 0.0)) voxel_size = registration.thresholds.merge_voxel_m > 0.0 ? registration.thresholds.merge_voxel_m : 0.01;
  std::vector<Source> sources;
  for (std::size_t k = 0; k < registration.stations.size(); ++k) {
    const StationResult& s = registration.stations[k];
    if (!s.registered) continue;
    Source src;
    src.k = k;
    const bool kept = k < registration.kept.size() && !registration.kept[k].cloud_level.empty() &&
                      registration.kept[k].voxel_m <= voxel_size + 1e-12;
    if (kept) {
      src.cloud = &registration.kept[k].cloud_level;
      src.weights = &registration.kept[k].counts;
      src.T_world_cloud = s.T_world_scan * rotation_pose(s.R_level_scan.transpose());  // the levelled frame
    } else {
      // A grid finer than the kept one: the scan again, as conditioning kept it.
      auto cloud = load(k);
      if (!cloud) return std::move(cloud).error();
      const auto min_r2 = static_cast<float>(registration.min_range_m * registration.min_range_m);
      const bool has_intensity = cloud->intensity.size() == cloud->size();
      for (std::size_t i = 0; i < cloud->size(); ++i) {
        const Eigen::Vector3f& p = cloud->points[i];
        if (p.allFinite() && p.squaredNorm() >= min_r2) src.loaded.push_back(p, has_intensity ? cloud->intensity[i] : 0.0f);
      }
      src.T_world_cloud = s.T_world_scan;
    }
    sources.push_back(std::move(src));
  }
  for (auto& src : sources) {
    if (src.cloud == nullptr) src.cloud = &src.loaded;
  }
  if (sources.empty()) return PointCloud{};

  // One grid for all: its origin below every scan's box in the world.
  const double inv = 1.0 / voxel_size;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector3d hi = -lo;
  for (const auto& src : sources) {
    Eigen::AlignedBox3d box;
    for (const auto& p : src.cloud->points) box.extend(p.cast<double>());
    if (box.isEmpty()) continue;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d w = src.T_world_cloud * box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c));
      lo = lo.cwiseMin(w);
      hi = hi.cwiseMax(w);
    }
  }
  const Eigen::Vector3d extent = (hi - lo) * inv;
  if (extent.maxCoeff() >= static_cast<double>(1u << 21) - 2.0) {
    return make_error(Errc::invalid_argument, "merge: the registered scans span more than 2^21 voxels of " + std::to_string(voxel_size) +
                                                  " m on one axis (is the site in metres?)");
  }
  const Eigen::Vector3d origin = lo - Eigen::Vector3d::Constant(voxel_size);

  ProgressOptions options = progress_options;
  options.unit = "scans";
  ProgressReporter progress("merging", sources.size(), options);
  std::vector<std::vector<VoxelSum>> lists(sources.size());
  std::atomic<std::size_t> next{0};
  std::mutex progress_mutex;
  const auto reduce_scan = [&](std::size_t s) {
    const Source& src = sources[s];
    const PointCloud& c = *src.cloud;
    const bool has_intensity = c.intensity.size() == c.size();
    const Eigen::Matrix3d R = src.T_world_cloud.linear();
    const Eigen::Vector3d t = src.T_world_cloud.translation() - origin;
    struct Keyed {
      std::uint64_t key;
      std::uint32_t index;
      bool operator<(const Keyed& o) const { return key < o.key; }
    };
    std::vector<Keyed> keyed(c.size());
    std::vector<Eigen::Vector3f> world(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
      const Eigen::Vector3d w = R * c.points[i].cast<double>() + t;
      world[i] = (w + origin).cast<float>();
      const auto x = static_cast<std::uint64_t>(w.x() * inv), y = static_cast<std::uint64_t>(w.y() * inv),
                 z = static_cast<std::uint64_t>(w.z() * inv);
      keyed[i] = {(z << 42) | (y << 21) | x, static_cast<std::uint32_t>(i)};
    }
    std::sort(keyed.begin(), keyed.end());
    std::vector<VoxelSum>& out = lists[s];
    for (std::size_t b = 0; b < keyed.size();) {
      std::size_t e = b;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double isum = 0.0, wsum = 0.0;
      while (e < keyed.size() && keyed[e].key == keyed[b].key) {
        const std::uint32_t i = keyed[e].index;
        const double w = src.weights != nullptr ? static_cast<double>((*src.weights)[i]) : 1.0;
        sum += w * world[i].cast<double>();
        isum += w * (has_intensity ? static_cast<double>(c.intensity[i]) : 0.0);
        wsum += w;
        ++e;
      }
      out.push_back({keyed[b].key, (sum / wsum).cast<float>(), static_cast<float>(isum / wsum), static_cast<std::uint32_t>(wsum)});
      b = e;
    }
    std::lock_guard lock(progress_mutex);
    progress.advance();
  };
  const std::size_t workers = std::min<std::size_t>(sources.size(), static_cast<std::size_t>(detail::resolve_threads(threads)));
  {
    const auto work = [&] {
      for (std::size_t s = next++; s < sources.size(); s = next++) reduce_scan(s);
    };
    std::vector<std::thread> pool;
    for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(work);
    work();
    for (auto& th : pool) th.join();
  }
  progress.finish();

  // The scans' sorted lists merged: a voxel several scans fill gets their weighted centroid.
  std::size_t total = 0;
  for (const auto& l : lists) total += l.size();
  PointCloud merged;
  merged.reserve(total);
  using Head = std::pair<std::uint64_t, std::size_t>;  // key, list
  std::priority_queue<Head, std::vector<Head>, std::greater<>> heap;
  std::vector<std::size_t> at(lists.size(), 0);
  for (std::size_t l = 0; l < lists.size(); ++l) {
    if (!lists[l].empty()) heap.push({lists[l][0].key, l});
  }
  while (!heap.empty()) {
    const std::uint64_t key = heap.top().first;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double isum = 0.0, wsum = 0.0;
    while (!heap.empty() && heap.top().first == key) {
      const std::size_t l = heap.top().second;
      heap.pop();
      const VoxelSum& v = lists[l][at[l]];
      sum += static_cast<double>(v.weight) * v.centroid.cast<double>();
      isum += static_cast<double>(v.weight) * static_cast<double>(v.intensity);
      wsum += static_cast<double>(v.weight);
      if (++at[l] < lists[l].size()) heap.push({lists[l][at[l]].key, l});
    }
    merged.push_back((sum / wsum).cast<float>(), static_cast<float>(isum / wsum));
  }
  return merged;
}

}  // namespace tlsbim::reg

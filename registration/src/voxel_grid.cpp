#include "tlsbim/registration/voxel_grid.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "parallel.hpp"

namespace tlsbim::reg {
namespace {

struct KeyIndex {
  std::uint64_t key;
  std::uint32_t index;
};

constexpr std::uint64_t kSkip = std::numeric_limits<std::uint64_t>::max();  // non-finite point

// LSD radix sort on the low `bits` bits of the key, 11 bits per pass.
void radix_sort(std::vector<KeyIndex>& items, int bits) {
  constexpr int kDigit = 11;
  constexpr std::size_t kBuckets = std::size_t{1} << kDigit;
  std::vector<KeyIndex> scratch(items.size());
  for (int shift = 0; shift < bits; shift += kDigit) {
    std::array<std::size_t, kBuckets> count{};
    for (const auto& it : items) ++count[(it.key >> shift) & (kBuckets - 1)];
    std::size_t sum = 0;
    for (auto& c : count) {
      const std::size_t n = c;
      c = sum;
      sum += n;
    }
    for (const auto& it : items) scratch[count[(it.key >> shift) & (kBuckets - 1)]++] = it;
    items.swap(scratch);
  }
}

struct Bounds {
  std::array<std::int64_t, 3> lo{std::numeric_limits<std::int64_t>::max(), std::numeric_limits<std::int64_t>::max(),
                                 std::numeric_limits<std::int64_t>::max()};
  std::array<std::int64_t, 3> hi{std::numeric_limits<std::int64_t>::min(), std::numeric_limits<std::int64_t>::min(),
                                 std::numeric_limits<std::int64_t>::min()};
  std::size_t finite = 0;
};

// The centroids (and mean intensity, mean normal) of the sorted items [begin, end), each
// point weighted by `weights` when given; `counts` receives each voxel's total weight.
void reduce_runs(const PointCloud& cloud, const std::vector<std::uint32_t>* weights, const std::vector<KeyIndex>& items, std::size_t begin,
                 std::size_t end, PointCloud& out, std::vector<std::uint32_t>* counts) {
  const bool normals = cloud.has_normals();
  const bool intensity = cloud.intensity.size() == cloud.size();
  for (std::size_t b = begin; b < end;) {
    std::size_t e = b;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector3f nsum = Eigen::Vector3f::Zero();
    double isum = 0.0, wsum = 0.0;
    while (e < end && items[e].key == items[b].key) {
      const std::uint32_t i = items[e].index;
      const double w = weights != nullptr ? static_cast<double>((*weights)[i]) : 1.0;
      sum += w * cloud.points[i].cast<double>();
      if (intensity) isum += w * static_cast<double>(cloud.intensity[i]);
      if (normals) nsum += static_cast<float>(w) * cloud.normals[i];
      wsum += w;
      ++e;
    }
    const double n = std::max(wsum, 1e-12);
    out.push_back((sum / n).cast<float>(), static_cast<float>(isum / n));
    if (counts != nullptr) counts->push_back(static_cast<std::uint32_t>(std::lround(wsum)));
    if (normals) {
      const float len = nsum.norm();
      out.normals.push_back(len > 1e-6f ? Eigen::Vector3f(nsum / len) : cloud.normals[items[b].index]);
    }
    b = e;
  }
}

Result<PointCloud> downsample(const PointCloud& cloud, const std::vector<std::uint32_t>* weights, double voxel_size, int threads,
                              std::vector<std::uint32_t>* counts) {
  if (counts != nullptr) counts->clear();
  if (weights != nullptr && weights->size() != cloud.size()) {
    return make_error(Errc::invalid_argument, "voxel grid: " + std::to_string(weights->size()) + " weights for " + std::to_string(cloud.size()) + " points");
  }
  if (!(voxel_size > 0.0)) return make_error(Errc::invalid_argument, "voxel size must be positive, got " + std::to_string(voxel_size));
  if ((!cloud.intensity.empty() && cloud.intensity.size() != cloud.size()) || (cloud.has_normals() && cloud.normals.size() != cloud.size())) {
    return make_error(Errc::invalid_argument, "voxel grid: point cloud arrays have different lengths");
  }
  if (cloud.size() > std::numeric_limits<std::uint32_t>::max()) {
    return make_error(Errc::invalid_argument, "voxel grid: more than 2^32 points");
  }
  const std::size_t n = cloud.size();
  const double inv = 1.0 / voxel_size;
  auto cell_of = [inv](float v) { return static_cast<std::int64_t>(std::floor(static_cast<double>(v) * inv)); };

  // Bounds in voxel units, per worker, then combined.
  const std::size_t workers = detail::worker_count(n, threads, 65536);
  std::vector<Bounds> partial(workers);
  detail::parallel_for(
      n, threads,
      [&](std::size_t begin, std::size_t end, std::size_t w) {
        Bounds& B = partial[w];
        for (std::size_t i = begin; i < end; ++i) {
          const Eigen::Vector3f& p = cloud.points[i];
          if (!p.allFinite()) continue;
          ++B.finite;
          for (int a = 0; a < 3; ++a) {
            const std::int64_t c = cell_of(p[a]);
            B.lo[static_cast<std::size_t>(a)] = std::min(B.lo[static_cast<std::size_t>(a)], c);
            B.hi[static_cast<std::size_t>(a)] = std::max(B.hi[static_cast<std::size_t>(a)], c);
          }
        }
      },
      65536);
  Bounds all;
  for (const Bounds& B : partial) {
    all.finite += B.finite;
    for (std::size_t a = 0; a < 3; ++a) {
      all.lo[a] = std::min(all.lo[a], B.lo[a]);
      all.hi[a] = std::max(all.hi[a], B.hi[a]);
    }
  }
  PointCloud out;
  if (all.finite == 0) return out;
  std::uint64_t extent[3];
  int bits = 0;
  for (std::size_t a = 0; a < 3; ++a) {
    extent[a] = static_cast<std::uint64_t>(all.hi[a] - all.lo[a] + 1);
    if (extent[a] > (std::uint64_t{1} << 21)) {
      return make_error(Errc::invalid_argument, "voxel grid: the cloud spans more than 2^21 voxels of " + std::to_string(voxel_size) +
                                                    " m on one axis");
    }
    int b = 0;
    while ((std::uint64_t{1} << b) < extent[a]) ++b;
    bits += b;
  }

  // Keys in parallel; non-finite points get kSkip and sort last.
  std::vector<KeyIndex> items(n);
  detail::parallel_for(
      n, threads,
      [&](std::size_t begin, std::size_t end, std::size_t) {
        for (std::size_t i = begin; i < end; ++i) {
          const Eigen::Vector3f& p = cloud.points[i];
          if (!p.allFinite()) {
            items[i] = {kSkip, static_cast<std::uint32_t>(i)};
            continue;
          }
          const auto x = static_cast<std::uint64_t>(cell_of(p.x()) - all.lo[0]), y = static_cast<std::uint64_t>(cell_of(p.y()) - all.lo[1]),
                     z = static_cast<std::uint64_t>(cell_of(p.z()) - all.lo[2]);
          items[i] = {x + extent[0] * (y + extent[1] * z), static_cast<std::uint32_t>(i)};
        }
      },
      65536);
  if (all.finite < n) {
    items.erase(std::remove_if(items.begin(), items.end(), [](const KeyIndex& k) { return k.key == kSkip; }), items.end());
  }
  radix_sort(items, bits);

  // Runs of equal keys, reduced in parallel over chunks that start at a run boundary.
  const std::size_t m = items.size();
  const std::size_t chunks = detail::worker_count(m, threads, 65536);
  std::vector<std::size_t> cut(chunks + 1, m);
  cut[0] = 0;
  for (std::size_t c = 1; c < chunks; ++c) {
    std::size_t at = std::max(cut[c - 1], c * m / chunks);
    while (at > 0 && at < m && items[at].key == items[at - 1].key) ++at;
    cut[c] = at;
  }
  std::vector<PointCloud> pieces(chunks);
  std::vector<std::vector<std::uint32_t>> piece_counts(chunks);
  detail::parallel_for(
      chunks, threads, [&](std::size_t begin, std::size_t end, std::size_t) {
        for (std::size_t c = begin; c < end; ++c) {
          pieces[c].reserve((cut[c + 1] - cut[c]) / 2 + 1);
          reduce_runs(cloud, weights, items, cut[c], cut[c + 1], pieces[c], counts != nullptr ? &piece_counts[c] : nullptr);
        }
      },
      1);
  if (counts != nullptr) {
    for (const auto& c : piece_counts) counts->insert(counts->end(), c.begin(), c.end());
  }
  if (chunks == 1) return std::move(pieces[0]);
  std::size_t total = 0;
  for (const auto& p : pieces) total += p.size();
  out.reserve(total);
  for (const auto& p : pieces) out.append(p);
  return out;
}

}  // namespace

Result<PointCloud> voxel_downsample(const PointCloud& cloud, double voxel_size, int threads) {
  return downsample(cloud, nullptr, voxel_size, threads, nullptr);
}

Result<PointCloud> voxel_downsample_weighted(const PointCloud& cloud, const std::vector<std::uint32_t>* weights, double voxel_size,
                                             std::vector<std::uint32_t>& counts, int threads) {
  return downsample(cloud, weights, voxel_size, threads, &counts);
}

std::vector<std::size_t> strided_subset(std::size_t n, std::size_t max_points) {
  std::vector<std::size_t> idx;
  if (n == 0) return idx;
  if (max_points == 0 || n <= max_points) {
    idx.resize(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = i;
    return idx;
  }
  // Fractional stride so that exactly max_points indices spread over the whole range.
  idx.reserve(max_points);
  for (std::size_t k = 0; k < max_points; ++k) idx.push_back(k * n / max_points);
  return idx;
}

}  // namespace tlsbim::reg

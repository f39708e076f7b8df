#include "tlsbim/registration/voxel_grid.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace tlsbim::reg {
namespace {

struct KeyIndex {
  std::uint64_t key;
  std::uint32_t index;
};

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

}  // namespace

Result<PointCloud> voxel_downsample(const PointCloud& cloud, double voxel_size) {
  if (!(voxel_size > 0.0)) return make_error(Errc::invalid_argument, "voxel size must be positive, got " + std::to_string(voxel_size));
  if (!is_consistent(cloud)) return make_error(Errc::invalid_argument, "voxel grid: point cloud arrays have different lengths");
  if (cloud.size() > std::numeric_limits<std::uint32_t>::max()) {
    return make_error(Errc::invalid_argument, "voxel grid: more than 2^32 points");
  }
  const double inv = 1.0 / voxel_size;
  std::int64_t lo[3] = {std::numeric_limits<std::int64_t>::max(), std::numeric_limits<std::int64_t>::max(),
                        std::numeric_limits<std::int64_t>::max()};
  std::int64_t hi[3] = {std::numeric_limits<std::int64_t>::min(), std::numeric_limits<std::int64_t>::min(),
                        std::numeric_limits<std::int64_t>::min()};
  auto cell_of = [inv](float v) { return static_cast<std::int64_t>(std::floor(static_cast<double>(v) * inv)); };
  std::size_t finite = 0;
  for (const Eigen::Vector3f& p : cloud.points) {
    if (!p.allFinite()) continue;
    ++finite;
    for (int a = 0; a < 3; ++a) {
      const std::int64_t c = cell_of(p[a]);
      lo[a] = std::min(lo[a], c);
      hi[a] = std::max(hi[a], c);
    }
  }
  PointCloud out;
  if (finite == 0) return out;
  std::uint64_t extent[3];
  int bits = 0;
  for (int a = 0; a < 3; ++a) {
    extent[a] = static_cast<std::uint64_t>(hi[a] - lo[a] + 1);
    if (extent[a] > (std::uint64_t{1} << 21)) {
      return make_error(Errc::invalid_argument, "voxel grid: the cloud spans more than 2^21 voxels of " + std::to_string(voxel_size) +
                                                    " m on one axis");
    }
    int b = 0;
    while ((std::uint64_t{1} << b) < extent[a]) ++b;
    bits += b;
  }
  std::vector<KeyIndex> items;
  items.reserve(finite);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!p.allFinite()) continue;
    const auto x = static_cast<std::uint64_t>(cell_of(p.x()) - lo[0]), y = static_cast<std::uint64_t>(cell_of(p.y()) - lo[1]),
               z = static_cast<std::uint64_t>(cell_of(p.z()) - lo[2]);
    items.push_back({x + extent[0] * (y + extent[1] * z), static_cast<std::uint32_t>(i)});
  }
  radix_sort(items, bits);

  const bool normals = cloud.has_normals();
  const bool intensity = cloud.intensity.size() == cloud.size();
  out.reserve(items.size() / 2);
  if (normals) out.normals.reserve(items.size() / 2);
  for (std::size_t b = 0; b < items.size();) {
    std::size_t e = b;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector3f nsum = Eigen::Vector3f::Zero();
    double isum = 0.0;
    while (e < items.size() && items[e].key == items[b].key) {
      const std::uint32_t i = items[e].index;
      sum += cloud.points[i].cast<double>();
      if (intensity) isum += static_cast<double>(cloud.intensity[i]);
      if (normals) nsum += cloud.normals[i];
      ++e;
    }
    const double n = static_cast<double>(e - b);
    out.push_back((sum / n).cast<float>(), static_cast<float>(isum / n));
    if (normals) {
      const float len = nsum.norm();
      out.normals.push_back(len > 1e-6f ? Eigen::Vector3f(nsum / len) : cloud.normals[items[b].index]);
    }
    b = e;
  }
  return out;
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

// Voxel-grid downsampling: one point per occupied cubic voxel, the centroid of the points
// that fall in it (intensity averaged, normals averaged and renormalised when present).
// Keys are sorted by a radix sort, so the output is ordered voxel by voxel (x fastest), and
// spatially coherent, which later kd-tree builds and strided subsampling rely on.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"

namespace tlsbim::reg {

// Intensity may be absent (the output's is then 0). Non-finite points are skipped. Fails only for voxel_size <= 0 or extents of more than
// 2^21 voxels per axis (10 km at 5 mm).
Result<PointCloud> voxel_downsample(const PointCloud& cloud, double voxel_size, int threads = 0);

// The same with a weight per point (the raw points a point stands for; all 1 when `weights`
// is null): centroids and intensities are weighted means, and `counts` receives each
// output point's total weight.
Result<PointCloud> voxel_downsample_weighted(const PointCloud& cloud, const std::vector<std::uint32_t>* weights, double voxel_size,
                                             std::vector<std::uint32_t>& counts, int threads = 0);

// Every `stride`-th index such that at most max_points remain (all when max_points == 0).
std::vector<std::size_t> strided_subset(std::size_t n, std::size_t max_points);

}  // namespace tlsbim::reg

// Points as x y z intensity float records, in chunks of 64 Ki points: the body of binary
// PCD and PLY files (pcd_io.cpp, point_file.cpp). Internal to common/.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

#include "tlsbim/common/point_cloud.hpp"

namespace tlsbim {

// Calls write(const float* records, std::size_t points) for each chunk; stops and returns
// false as soon as write does.
template <class Write>
bool write_xyzi_records(const PointCloud& cloud, Write&& write) {
  constexpr std::size_t kChunk = std::size_t{1} << 16;
  std::vector<float> records(4 * std::min(cloud.size(), kChunk));
  for (std::size_t done = 0; done < cloud.size();) {
    const std::size_t m = std::min(cloud.size() - done, kChunk);
    for (std::size_t i = 0; i < m; ++i) {
      const Eigen::Vector3f& p = cloud.points[done + i];
      records[4 * i] = p.x();
      records[4 * i + 1] = p.y();
      records[4 * i + 2] = p.z();
      records[4 * i + 3] = cloud.intensity[done + i];
    }
    if (!write(records.data(), m)) return false;
    done += m;
  }
  return true;
}

}  // namespace tlsbim

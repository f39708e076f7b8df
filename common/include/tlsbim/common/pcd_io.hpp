// PCD files (binary) through PCL's reader and writer. Writes are atomic: a file appears
// under its name only when complete (temporary name, fsync, rename).
#pragma once

#include <filesystem>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"

namespace tlsbim {

// Writes x y z intensity (+ normal_x normal_y normal_z when present) as binary PCD.
Status write_pcd(const std::filesystem::path& path, const PointCloud& cloud);

// Reads a PCD with at least x y z; intensity and normals when present. NaN points dropped.
Result<PointCloud> read_pcd(const std::filesystem::path& path);

}  // namespace tlsbim

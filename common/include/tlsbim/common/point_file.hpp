// Scan files as surveyors bring them: PCD, PLY, PTX, XYZ/TXT columns and E57, read into
// scans in their scanner frame with the file's pose when it has one. Each reader checks its
// header completely before it allocates or reads a point; an error is one printable line
// naming the file, what is wrong and where (the line, the property, the E57 page).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/pose.hpp"

namespace tlsbim {

enum class PointFormat { pcd, ply, ptx, xyz, e57 };
const char* format_name(PointFormat format);

// By the file's first bytes (ASTM-E57, ply, a PCD header key), else by its extension.
Result<PointFormat> detect_point_format(const std::filesystem::path& path);

struct FileScan {
  std::string label;                 // within the file: "scan 2 'Station 3'"; empty for a one-scan file
  PointCloud cloud_scan;             // finite, valid points in metres, scanner frame
  std::optional<Pose> T_world_scan;  // the file's pose (E57 pose, PTX matrix, PCD VIEWPOINT), in metres
  std::uint64_t records = 0;         // records read
  std::uint64_t invalid = 0;         // flagged invalid by the format (E57 invalid state, PTX 0 0 0)
  std::uint64_t non_finite = 0;      // NaN or infinite coordinates (dropped and counted)
};

struct PointFileOptions {
  double scale_to_m = 1.0;  // file units to metres
};

// Calls `each` with every scan of the file in turn (E57 and PTX may hold several), one scan
// in memory at a time; stops at the first error, the reader's or the callback's.
Status for_each_scan(const std::filesystem::path& path, const PointFileOptions& options, const std::function<Status(FileScan&&)>& each);

// PLY: ascii, binary_little_endian, binary_big_endian; vertex x y z (float or double),
// intensity (intensity, scalar_intensity, scalar_Intensity) or red/green/blue as grey.
Result<FileScan> read_ply(const std::filesystem::path& path);
// Writes binary little-endian PLY: vertex float x y z, float intensity. Atomic.
Status write_ply(const std::filesystem::path& path, const PointCloud& cloud);

}  // namespace tlsbim

// PCD files (PCL's format, versions 0.5-0.7), read and written by our own code: the header
// is validated completely (every key known, sizes and counts in range, the data as long as
// the header promises) before anything is allocated, so a malformed file is an error that
// names the file and the key, never a crash. Encodings: ascii, binary, binary_compressed
// (LZF). Writes are atomic: a file appears under its name only when complete.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/pose.hpp"

namespace tlsbim {

// Writes x y z intensity (+ normal_x normal_y normal_z when present) as binary PCD.
Status write_pcd(const std::filesystem::path& path, const PointCloud& cloud);

// Writes binary x y z intensity PCD chunk by chunk, so that a scan of any size goes to disk
// in bounded memory; the file appears under its name only when finish() succeeds (until
// then it is a temporary, removed if the writer is dropped).
class PcdStreamWriter {
 public:
  static Result<PcdStreamWriter> create(const std::filesystem::path& path);
  PcdStreamWriter(PcdStreamWriter&& o) noexcept;
  PcdStreamWriter& operator=(PcdStreamWriter&&) = delete;
  ~PcdStreamWriter();

  Status append(const PointCloud& chunk);
  Status finish();  // the header's counts, fsync, rename; refuses a file of no points
  std::uint64_t points() const { return points_; }

 private:
  PcdStreamWriter(std::filesystem::path path, std::filesystem::path tmp, std::FILE* file)
      : path_(std::move(path)), tmp_(std::move(tmp)), file_(file) {}
  std::filesystem::path path_, tmp_;
  std::FILE* file_ = nullptr;
  std::uint64_t points_ = 0;
  bool failed_ = false;
};

struct PcdScan {
  PointCloud cloud;                   // every record, non-finite ones included
  std::optional<Pose> T_viewpoint;    // VIEWPOINT, when it is not the identity
  std::uint64_t non_finite = 0;       // records with a NaN or infinite coordinate
  bool intensity = false;             // the file had intensity (else grey from rgb, else 0.5)
};

// Reads a PCD with at least x y z (float or double); intensity (any numeric type, scaled
// to [0, 1]), rgb/rgba (as grey when there is no intensity) and normals when present.
Result<PcdScan> read_pcd_scan(const std::filesystem::path& path);

// The number of points a PCD file's header declares (the header is validated, the data's
// length checked for binary files; nothing else is read).
Result<std::uint64_t> pcd_point_count(const std::filesystem::path& path);

// read_pcd_scan's cloud. Non-finite points are kept: the stages count and report them.
Result<PointCloud> read_pcd(const std::filesystem::path& path);

}  // namespace tlsbim

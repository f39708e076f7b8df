// E57 files (ASTM E2807), read and written from the standard itself: no Debian package
// offers a C++ E57 library (docs/e57.md says what is covered and how it is tested).
//
// A file is a sequence of 1024-byte pages, each 1020 bytes of data and the CRC-32C of them;
// a 48-byte header on page 0; an XML section describing the scans (`data3D`), each with its
// pose and a compressed vector of points in binary sections of data packets, every field
// (cartesianX, intensity, ...) a byte stream of floats or bit-packed integers.
//
// Reading checks every page's CRC as it is read and every header, length and offset before
// it is used; an error names the file and where (the page, the scan, the field). Scans are
// read one at a time, packet by packet, so memory is one scan's points plus one packet.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/pose.hpp"

namespace tlsbim {

// One data3D entry as the XML describes it.
struct E57ScanInfo {
  std::string name, guid;
  std::uint64_t records = 0;          // recordCount of its points
  std::optional<Pose> T_world_scan;   // the scan's pose, when the file gives one
  std::vector<std::string> fields;    // the prototype's field names, in order
  bool cartesian = false, spherical = false, intensity = false, colour = false;
};

// What reading a scan found besides its points.
struct E57ScanCounts {
  std::uint64_t records = 0;      // records decoded
  std::uint64_t invalid = 0;      // flagged invalid (cartesianInvalidState / sphericalInvalidState != 0)
  std::uint64_t non_finite = 0;   // NaN or Inf coordinates
};

struct E57ReadOptions {
  double scale_to_m = 1.0;  // file units to metres (--units)
};

class E57Reader {
 public:
  // Opens the file and checks its header, page 0 and its XML section.
  static Result<E57Reader> open(const std::filesystem::path& path);

  const std::vector<E57ScanInfo>& scans() const { return scans_; }

  // Scan k's valid points in its own frame (the pose is not applied), intensity in [0, 1]
  // (from intensityLimits, else the prototype's range, else grey from colour, else 0.5).
  Result<PointCloud> read_scan(std::size_t k, const E57ReadOptions& options = {}, E57ScanCounts* counts = nullptr) const;

  // The same points in chunks of at most `chunk_points`, handed to `sink` as they are
  // decoded, so that a scan of any size is read in bounded memory.
  using ChunkSink = std::function<Status(const PointCloud& chunk)>;
  Status read_scan_chunks(std::size_t k, const E57ReadOptions& options, const ChunkSink& sink, E57ScanCounts* counts = nullptr,
                          std::size_t chunk_points = std::size_t{1} << 20) const;

  struct Layout;  // the decoded XML (e57_io.cpp)
  E57Reader(E57Reader&&) noexcept;
  E57Reader& operator=(E57Reader&&) noexcept;
  ~E57Reader();

 private:
  E57Reader();
  std::filesystem::path path_;
  std::uint64_t physical_length_ = 0;
  std::vector<E57ScanInfo> scans_;
  std::unique_ptr<Layout> layout_;
};

enum class E57Coordinates {
  cartesian_float,   // cartesianX/Y/Z as double-precision floats
  cartesian_scaled,  // as ScaledInteger at E57WriteOptions::resolution_m, bit-packed
  spherical,         // sphericalRange/Azimuth/Elevation as doubles
};

struct E57WriteOptions {
  E57Coordinates coordinates = E57Coordinates::cartesian_float;
  double resolution_m = 1e-4;  // ScaledInteger scale (cartesian_scaled)
  bool colour = false;         // colorRed/Green/Blue (grey from intensity), 8-bit integers
  bool invalid_flags = false;  // cartesianInvalidState (or sphericalInvalidState) per point
};

struct E57WriteScan {
  std::string name;
  const PointCloud* cloud_scan = nullptr;  // points in the scan's frame
  Pose T_world_scan = Pose::Identity();    // written as the scan's pose
  const std::vector<char>* invalid = nullptr;  // optional, per point: written flagged invalid (invalid_flags)
};

// Writes the scans as one E57 file, atomically (temporary name, fsync, rename).
Status write_e57(const std::filesystem::path& path, const std::vector<E57WriteScan>& scans, const E57WriteOptions& options = {});

// CRC-32C (Castagnoli, reflected, init and final xor 0xFFFFFFFF), the E57 page checksum.
std::uint32_t crc32c(const std::uint8_t* data, std::size_t size) noexcept;

}  // namespace tlsbim

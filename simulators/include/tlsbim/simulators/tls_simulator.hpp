// Ray-cast terrestrial laser scanner over a scene mesh (Embree). The scan pattern is a TLS's:
// the head turns through 360 deg in horizontal steps; at each step ("row") the mirror sweeps
// the vertical field of view. Range noise, incidence/material intensity, maximum range and
// mixed pixels at depth edges. Deterministic for a seed whatever the thread count. Finished
// rows can be handed out in scan order while the scan runs (ScanOptions::on_rows_done).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/mesh.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/scene/material.hpp"
#include "tlsbim/scene/scene.hpp"

namespace tlsbim::sim {

struct ScanPattern {
  int rows = 0;  // horizontal steps
  int cols = 0;  // vertical samples per row
  double horizontal_step_rad = 0.0, vertical_step_rad = 0.0;
  double elevation_min_rad = 0.0;
  std::size_t rays() const { return static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols); }
};
Result<ScanPattern> make_scan_pattern(const ScannerModel& scanner);

struct RayHit {
  double range = 0.0;
  Eigen::Vector3d normal_world{0.0, 0.0, 1.0};  // unit, facing the ray origin
  Material material = Material::plaster;
};

// Rows [first_row, first_row + row_count) of a running scan, all finished: their returns, in
// scan order, which are scan()'s points [first_point, first_point + points.size()).
struct FinishedRows {
  std::size_t first_row = 0, row_count = 0;
  std::size_t first_point = 0;
  std::span<const Eigen::Vector3f> points;
  std::span<const float> intensity;  // one per point
};

struct ScanOptions {
  std::uint64_t seed = 1;
  int threads = 0;  // 0 = hardware concurrency
  // Called from worker threads, possibly concurrently, with the number of rays just finished.
  std::function<void(std::size_t)> on_rays_done;
  // Called from worker threads, one call at a time and in row order, as soon as every row up
  // to the range's end is finished; the ranges tile the scan, so the calls' points
  // concatenated are exactly scan()'s result. The spans are valid during the call only. A
  // slow callback stalls the workers (the next range waits for it), so copy and return.
  std::function<void(const FinishedRows&)> on_rows_done;
};

struct ScanStats {
  std::size_t rays = 0;
  std::size_t returns = 0;
  std::size_t mixed_pixels = 0;
  double seconds = 0.0;
};

class TlsSimulator {
 public:
  // Builds the BVH once; scans at many poses reuse it.
  static Result<std::unique_ptr<TlsSimulator>> create(const TriangleMesh& mesh_world, const ScannerModel& scanner);
  virtual ~TlsSimulator() = default;

  // One scan from the scanner's optical centre at T_world_scanner; points in scanner frame.
  virtual PointCloud scan(const Eigen::Isometry3d& T_world_scanner, const ScanOptions& options,
                          ScanStats* stats = nullptr) const = 0;
  // One noiseless ray in world coordinates; nullopt when it hits nothing within max range.
  virtual std::optional<RayHit> cast(const Eigen::Vector3d& origin_world, const Eigen::Vector3d& direction_world) const = 0;

  virtual const ScanPattern& pattern() const = 0;
};

}  // namespace tlsbim::sim

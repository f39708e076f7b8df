// Internal to the structure stage: the top-view grid and the steps extract_structure chains.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/processing/structure.hpp"

namespace tlsbim::proc::detail {

// A top-view raster: pixel (col, row) covers [x0 + col p, x0 + (col+1) p) x [y0 + row p, ...).
struct Grid {
  Eigen::Vector2d origin{0, 0};
  double pixel = 0.02;
  int cols = 0, rows = 0;

  bool to_pixel(double x, double y, int& col, int& row) const {
    col = static_cast<int>(std::floor((x - origin.x()) / pixel));
    row = static_cast<int>(std::floor((y - origin.y()) / pixel));
    return col >= 0 && row >= 0 && col < cols && row < rows;
  }
  Eigen::Vector2d centre(double col, double row) const {
    return {origin.x() + (col + 0.5) * pixel, origin.y() + (row + 0.5) * pixel};
  }
};

// Horizontal slabs of the voxel space (the paper's M_f and M_c).
struct Slabs {
  Eigen::Vector4d floor_plane{0, 0, 1, 0};    // normal up
  Eigen::Vector4d ceiling_plane{0, 0, -1, 0}; // normal down
  double floor_z = 0.0, ceiling_z = 0.0;
  double sigma = 0.0;    // noise across the floor slab
  double epsilon = 0.0;  // voxel size: slab thickness, with (ceiling - floor) an integer multiple
  std::size_t floor_points = 0, ceiling_points = 0;
};

// Floor and ceiling of the points `subset` (all points when empty), near `hint` when given.
// A layer whose points lie within `self_return_radius` (horizontally) of the stations is the
// platform's own returns and is never taken (none when `stations` is empty).
Result<Slabs> find_slabs(const PointCloud& cloud, const std::vector<std::size_t>& subset, double fixed_epsilon,
                         const Slabs* hint, const std::vector<Eigen::Vector3d>& stations = {}, double self_return_radius = 0.0,
                         double noise_hint = 0.0, std::vector<std::string>* notes = nullptr, int threads = 1);

double height_above(const Eigen::Vector4d& plane, const Eigen::Vector3f& p);

struct RoomRegion {
  cv::Mat mask;  // CV_8U, 255 inside (holes filled)
  std::vector<int> stations;
  double area = 0.0;
};

// Rooms as connected regions of the ceiling slab seen from above, each holding a station.
std::vector<RoomRegion> segment_rooms(const PointCloud& cloud, const Grid& grid, const Slabs& slabs,
                                      const std::vector<Eigen::Vector3d>& stations, const StructureConfig& config,
                                      const StructureScale& scale, std::vector<std::string>& notes);

// A wall hypothesis from the top view: a line through the room boundary, in loop order.
struct WallCandidate {
  Eigen::Vector2d point{0, 0};      // on the line
  Eigen::Vector2d direction{1, 0};  // along the boundary, counter-clockwise
  Eigen::Vector2d inward{0, 1};     // into the room
  double u0 = 0.0, u1 = 0.0;        // extent of its boundary run along `direction` from `point`
  bool step = false;                // put between two parallel walls a step apart (not a Hough run)
};

// Boundary of the region -> dilated boundary image -> Hough lines -> boundary runs per line.
std::vector<WallCandidate> hough_wall_candidates(const RoomRegion& region, const Grid& grid, const StructureConfig& config);

}  // namespace tlsbim::proc::detail

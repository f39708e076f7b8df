// Internal: a room's furniture points (its cloud less walls, floor, ceiling and columns) and
// the compact regions of a horizontal slice of them, with their principal frames.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/processing/model.hpp"

namespace tlsbim::furn::detail {

using V2 = Eigen::Vector2d;
using V3 = Eigen::Vector3d;

// Points of a room's furniture: inside its outline, this far from its walls, its columns and
// its floor and ceiling (the slabs' noise is not furniture).
constexpr double kWallMargin = 0.04;
constexpr double kFloorMargin = 0.015;

struct RoomCloud {
  std::string id;
  std::vector<V3> points;    // world
  std::vector<double> up;    // height above the room's floor
  std::vector<char> alive;   // not yet explained by a recognised item
  std::vector<V3> stations;
  std::vector<Eigen::Vector4d> walls;  // planes, normal into the room
  Eigen::Vector4d floor{0, 0, 1, 0};
  struct Band {
    Eigen::Vector4d plane;
    V2 start, end;
  };
  std::vector<Band> wall_bands;  // every wall of the room, whose points are left out near it

  // Where the room's cloud was left out (the floor's margin, a wall's band): a model's surface
  // there has no point near it whatever the fit, so it is no evidence either way (the noisy
  // school's round basket B03 in a corner, near both walls).
  bool left_out(const V3& p) const {
    if (p.z() - proc::z_on(floor, p.head<2>()) < kFloorMargin) return true;
    for (const Band& w : wall_bands) {
      const V2 dir = (w.end - w.start).normalized();
      const double u = dir.dot(p.head<2>() - w.start);
      if (std::abs(w.plane.head<3>().dot(p) + w.plane.w()) < kWallMargin && u > -kWallMargin && u < (w.end - w.start).norm() + kWallMargin) return true;
    }
    return false;
  }
};

RoomCloud room_cloud(const PointCloud& cloud, const proc::BuildingModel& model, const proc::Room& room, const std::vector<V3>& stations);

// A region of a slice image: its points' indices and its 2D principal frame.
struct Region {
  std::vector<std::size_t> points;
  V2 centre{0, 0}, major{1, 0};
  double length = 0.0, width = 0.0;  // extents along major and minor axes (2nd..98th percentile)
};

// A region's principal frame from its points: the scatter's axes, the extents along them
// (2nd..98th percentile) and their centre.
void measure(const RoomCloud& rc, Region& r);

// Compact regions of the alive points whose height lies in [z0, z1]: a binary image at
// `pixel`, closed over `close` pixels, 8-connected; `exclude` marks points left out.
std::vector<Region> slice_regions(const RoomCloud& rc, double z0, double z1, double pixel, int close, const std::vector<char>* exclude = nullptr);

// The region without its pixels of a single point: a vertical face stacks the slice's scan
// lines in one pixel, while mixed pixels and range noise past an edge scatter one by one
// (the square basket beside the living room's sofa on the rough profile: 0.40 x 0.33 m with
// them, 0.27 x 0.26 m without). Empty when too little is left.
std::optional<Region> stacked_part(const RoomCloud& rc, const Region& r, double pixel);

// The region measured along `dir` instead of its scatter axis: extents (2nd..98th percentile)
// and their centre, the longer side as its major axis.
Region along(const RoomCloud& rc, const Region& r, V2 dir);

}  // namespace tlsbim::furn::detail

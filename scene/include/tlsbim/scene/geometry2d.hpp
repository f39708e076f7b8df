// Plane geometry the scene needs: polygons, segments and footprints (oriented rectangles
// and circles) with the separating-axis overlap test.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace tlsbim::sim {

double signed_area(const std::vector<Eigen::Vector2d>& polygon);
bool segments_intersect(const Eigen::Vector2d& a0, const Eigen::Vector2d& a1, const Eigen::Vector2d& b0,
                        const Eigen::Vector2d& b1);
// True when no two non-adjacent edges touch and no two adjacent edges overlap.
bool is_simple(const std::vector<Eigen::Vector2d>& polygon);
bool point_in_polygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p);
double distance_to_segment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b);
double distance_to_boundary(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p);

// A footprint in the floor plane: an oriented rectangle or a circle.
struct Footprint {
  enum class Kind { rectangle, circle };
  Kind kind = Kind::rectangle;
  Eigen::Vector2d center{0.0, 0.0};
  Eigen::Vector2d half_size{0.0, 0.0};  // rectangle
  double yaw_rad = 0.0;                 // rectangle
  double radius = 0.0;                  // circle

  static Footprint rectangle(const Eigen::Vector2d& c, const Eigen::Vector2d& size, double yaw_rad);
  static Footprint circle(const Eigen::Vector2d& c, double r);
  std::vector<Eigen::Vector2d> corners() const;  // rectangle corners, counter-clockwise
};

// Footprints overlap (touching within `margin` counts as overlapping).
bool overlaps(const Footprint& a, const Footprint& b, double margin = 0.0);
// The whole footprint lies inside the polygon, at least `margin` from its boundary.
bool inside_polygon(const Footprint& f, const std::vector<Eigen::Vector2d>& polygon, double margin = 0.0);
bool contains(const Footprint& f, const Eigen::Vector2d& p, double margin = 0.0);

}  // namespace tlsbim::sim

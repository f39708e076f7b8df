// Least-squares primitives: planes (PCA), circles (Kasa 1976) and rectangles (minimum-area
// orientation, sides by least squares, after Chaudhuri & Samal 2007).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace tlsbim::proc {

struct PlaneFit {
  Eigen::Vector4d plane{0, 0, 1, 0};  // unit normal, n.x + d = 0
  double rms = 0.0;
  bool ok = false;
};
PlaneFit fit_plane(const std::vector<Eigen::Vector3d>& points);

struct CircleFit {
  Eigen::Vector2d center{0, 0};
  double radius = 0.0;
  double rms = 0.0;  // of |p - c| - r
  bool ok = false;
};
// Kasa: minimise sum (x^2 + y^2 + D x + E y + F)^2, linear in D, E, F.
CircleFit fit_circle_kasa(const std::vector<Eigen::Vector2d>& points);

struct RectangleFit {
  Eigen::Vector2d center{0, 0};
  Eigen::Vector2d size{0, 0};
  double yaw = 0.0;
  double rms = 0.0;  // of the distance to the nearest side
  bool ok = false;
};
// The orientation: the minimum-area rectangle's (searched over 180 yaws, which `threads`
// share: 0 = every core, the same result for any count) or the one at which the points'
// projections pile up sharpest (a box seen from one corner: two faces, an L), whichever
// leaves the smaller median distance to the sides.
RectangleFit fit_rectangle(const std::vector<Eigen::Vector2d>& points, int threads = 1);

}  // namespace tlsbim::proc

#include "tlsbim/scene/geometry2d.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tlsbim::sim {
namespace {

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

int orientation(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const double v = cross(b - a, c - a);
  constexpr double eps = 1e-12;
  return v > eps ? 1 : (v < -eps ? -1 : 0);
}

bool on_segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
  return std::min(a.x(), b.x()) - 1e-12 <= p.x() && p.x() <= std::max(a.x(), b.x()) + 1e-12 &&
         std::min(a.y(), b.y()) - 1e-12 <= p.y() && p.y() <= std::max(a.y(), b.y()) + 1e-12;
}

// Projections of a footprint onto a unit axis.
std::pair<double, double> project(const Footprint& f, const Eigen::Vector2d& axis) {
  if (f.kind == Footprint::Kind::circle) {
    const double c = f.center.dot(axis);
    return {c - f.radius, c + f.radius};
  }
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& p : f.corners()) {
    lo = std::min(lo, p.dot(axis));
    hi = std::max(hi, p.dot(axis));
  }
  return {lo, hi};
}

Eigen::Vector2d closest_point_on_rectangle(const Footprint& r, const Eigen::Vector2d& p) {
  const Eigen::Vector2d ax(std::cos(r.yaw_rad), std::sin(r.yaw_rad));
  const Eigen::Vector2d ay(-ax.y(), ax.x());
  const Eigen::Vector2d d = p - r.center;
  const double u = std::clamp(d.dot(ax), -r.half_size.x(), r.half_size.x());
  const double v = std::clamp(d.dot(ay), -r.half_size.y(), r.half_size.y());
  return r.center + u * ax + v * ay;
}

}  // namespace

double signed_area(const std::vector<Eigen::Vector2d>& polygon) {
  double a = 0.0;
  for (std::size_t i = 0; i < polygon.size(); ++i) a += cross(polygon[i], polygon[(i + 1) % polygon.size()]);
  return 0.5 * a;
}

bool segments_intersect(const Eigen::Vector2d& a0, const Eigen::Vector2d& a1, const Eigen::Vector2d& b0,
                        const Eigen::Vector2d& b1) {
  const int o1 = orientation(a0, a1, b0), o2 = orientation(a0, a1, b1);
  const int o3 = orientation(b0, b1, a0), o4 = orientation(b0, b1, a1);
  if (o1 != o2 && o3 != o4) return true;
  if (o1 == 0 && on_segment(a0, a1, b0)) return true;
  if (o2 == 0 && on_segment(a0, a1, b1)) return true;
  if (o3 == 0 && on_segment(b0, b1, a0)) return true;
  if (o4 == 0 && on_segment(b0, b1, a1)) return true;
  return false;
}

bool is_simple(const std::vector<Eigen::Vector2d>& polygon) {
  const std::size_t n = polygon.size();
  if (n < 3) return false;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& a0 = polygon[i];
    const auto& a1 = polygon[(i + 1) % n];
    if ((a1 - a0).norm() < 1e-9) return false;
    for (std::size_t j = i + 1; j < n; ++j) {
      const auto& b0 = polygon[j];
      const auto& b1 = polygon[(j + 1) % n];
      const bool adjacent = j == i + 1 || (i == 0 && j == n - 1);
      if (adjacent) {
        // Adjacent edges share one vertex; they must not fold back onto each other.
        const Eigen::Vector2d shared = j == i + 1 ? a1 : a0;
        const Eigen::Vector2d other_a = j == i + 1 ? a0 : a1;
        const Eigen::Vector2d other_b = j == i + 1 ? b1 : b0;
        if (orientation(shared, other_a, other_b) == 0 && (other_a - shared).dot(other_b - shared) > 0) return false;
        continue;
      }
      if (segments_intersect(a0, a1, b0, b1)) return false;
    }
  }
  return true;
}

bool point_in_polygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p) {
  bool inside = false;
  for (std::size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
    const auto& a = polygon[i];
    const auto& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

double distance_to_segment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

double distance_to_boundary(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p) {
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    d = std::min(d, distance_to_segment(p, polygon[i], polygon[(i + 1) % polygon.size()]));
  }
  return d;
}

Footprint Footprint::rectangle(const Eigen::Vector2d& c, const Eigen::Vector2d& size, double yaw) {
  Footprint f;
  f.kind = Kind::rectangle;
  f.center = c;
  f.half_size = 0.5 * size;
  f.yaw_rad = yaw;
  return f;
}

Footprint Footprint::circle(const Eigen::Vector2d& c, double r) {
  Footprint f;
  f.kind = Kind::circle;
  f.center = c;
  f.radius = r;
  return f;
}

std::vector<Eigen::Vector2d> Footprint::corners() const {
  const Eigen::Vector2d ax(std::cos(yaw_rad), std::sin(yaw_rad));
  const Eigen::Vector2d ay(-ax.y(), ax.x());
  const Eigen::Vector2d hx = half_size.x() * ax, hy = half_size.y() * ay;
  return {center - hx - hy, center + hx - hy, center + hx + hy, center - hx + hy};
}

bool overlaps(const Footprint& a, const Footprint& b, double margin) {
  using K = Footprint::Kind;
  if (a.kind == K::circle && b.kind == K::circle) return (a.center - b.center).norm() < a.radius + b.radius + margin;
  if (a.kind == K::circle) return overlaps(b, a, margin);
  if (b.kind == K::circle) {
    return (closest_point_on_rectangle(a, b.center) - b.center).norm() < b.radius + margin;
  }
  // Separating axis theorem for two oriented rectangles: the four edge normals.
  for (const double yaw : {a.yaw_rad, a.yaw_rad + M_PI_2, b.yaw_rad, b.yaw_rad + M_PI_2}) {
    const Eigen::Vector2d axis(std::cos(yaw), std::sin(yaw));
    const auto [a_lo, a_hi] = project(a, axis);
    const auto [b_lo, b_hi] = project(b, axis);
    if (a_hi + margin <= b_lo || b_hi + margin <= a_lo) return false;
  }
  return true;
}

bool inside_polygon(const Footprint& f, const std::vector<Eigen::Vector2d>& polygon, double margin) {
  if (!point_in_polygon(polygon, f.center)) return false;
  if (f.kind == Footprint::Kind::circle) return distance_to_boundary(polygon, f.center) >= f.radius + margin;
  const auto c = f.corners();
  for (std::size_t i = 0; i < 4; ++i) {
    if (!point_in_polygon(polygon, c[i])) return false;
    for (std::size_t k = 0; k < polygon.size(); ++k) {
      if (segments_intersect(c[i], c[(i + 1) % 4], polygon[k], polygon[(k + 1) % polygon.size()])) return false;
    }
  }
  if (margin > 0) {
    for (const auto& v : polygon) {
      if (contains(f, v, margin)) return false;
    }
    for (const auto& corner : c) {
      if (distance_to_boundary(polygon, corner) < margin) return false;
    }
  }
  return true;
}

bool contains(const Footprint& f, const Eigen::Vector2d& p, double margin) {
  if (f.kind == Footprint::Kind::circle) return (p - f.center).norm() < f.radius + margin;
  return (closest_point_on_rectangle(f, p) - p).norm() < margin ||
         ((closest_point_on_rectangle(f, p) - p).norm() == 0.0);
}

}  // namespace tlsbim::sim

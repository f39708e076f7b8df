#include "tlsbim/registration/overlap_graph.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "tlsbim/registration/voxel_grid.hpp"

namespace tlsbim::reg {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool cell_of(const RangeImage& image, const Eigen::Vector3d& p, double range, std::size_t& cell) {
  const double az = std::atan2(p.y(), p.x());
  const double el = std::asin(std::clamp(p.z() / range, -1.0, 1.0));
  const int c = static_cast<int>(std::floor((az + kPi) / image.step_rad));
  const int r = static_cast<int>(std::floor((el + kPi / 2) / image.step_rad));
  if (c < 0 || r < 0 || r >= image.rows) return false;
  cell = static_cast<std::size_t>(r) * static_cast<std::size_t>(image.cols) + static_cast<std::size_t>(c % image.cols);
  return true;
}

}  // namespace

RangeImage make_range_image(const std::vector<Eigen::Vector3f>& points_scan, double step_deg) {
  RangeImage image;
  image.step_rad = deg_to_rad(step_deg);
  image.cols = static_cast<int>(std::ceil(2.0 * kPi / image.step_rad));
  image.rows = static_cast<int>(std::ceil(kPi / image.step_rad)) + 1;
  image.min_range.assign(static_cast<std::size_t>(image.cols) * static_cast<std::size_t>(image.rows),
                         std::numeric_limits<float>::infinity());
  for (const Eigen::Vector3f& q : points_scan) {
    const Eigen::Vector3d p = q.cast<double>();
    const double range = p.norm();
    std::size_t cell = 0;
    if (range < 1e-6 || !cell_of(image, p, range, cell)) continue;
    image.min_range[cell] = std::min(image.min_range[cell], static_cast<float>(range));
  }
  image.min_range_3x3.assign(image.min_range.size(), std::numeric_limits<float>::infinity());
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) {
      float m = std::numeric_limits<float>::infinity();
      for (int dr = -1; dr <= 1; ++dr) {
        const int rr = r + dr;
        if (rr < 0 || rr >= image.rows) continue;
        for (int dc = -1; dc <= 1; ++dc) {
          const int cc = (c + dc + image.cols) % image.cols;
          m = std::min(m, image.min_range[static_cast<std::size_t>(rr) * static_cast<std::size_t>(image.cols) + static_cast<std::size_t>(cc)]);
        }
      }
      image.min_range_3x3[static_cast<std::size_t>(r) * static_cast<std::size_t>(image.cols) + static_cast<std::size_t>(c)] = m;
    }
  }
  return image;
}

FreeSpaceCheck check_free_space(const RangeImage& view, const std::vector<Eigen::Vector3f>& points_other,
                                const std::vector<Eigen::Vector3f>* normals_other, const Pose& T_view_other,
                                const FreeSpaceTolerance& tolerance, std::size_t max_points) {
  FreeSpaceCheck check;
  if (view.min_range.empty()) return check;
  const bool use_normals = normals_other != nullptr && normals_other->size() == points_other.size();
  std::vector<std::size_t> usable;
  usable.reserve(points_other.size());
  for (std::size_t i = 0; i < points_other.size(); ++i) {
    if (!use_normals || (*normals_other)[i].squaredNorm() > 0.5f) usable.push_back(i);
  }
  for (std::size_t k : strided_subset(usable.size(), max_points)) {
    const Eigen::Vector3d p = T_view_other * points_other[usable[k]].cast<double>();
    const double range = p.norm();
    std::size_t cell = 0;
    if (range < 0.5 || !cell_of(view, p, range, cell)) continue;
    const double seen = static_cast<double>(view.min_range[cell]);
    if (!std::isfinite(seen)) continue;  // the viewer measured nothing there: unknown, not free
    ++check.checked;
    const double nearest = static_cast<double>(view.min_range_3x3[cell]);
    if (range < nearest - tolerance.at(nearest)) {
      ++check.violations;
    } else if (range <= seen + tolerance.at(seen)) {
      ++check.consistent;
    }
  }
  return check;
}

double predicted_overlap(const KdTree& target, const std::vector<Eigen::Vector3f>& target_normals, const std::vector<Eigen::Vector3f>& source,
                         const std::vector<Eigen::Vector3f>& source_normals, const Pose& T_target_source, double distance,
                         double min_normal_cos, std::size_t max_points) {
  if (source.empty() || target.empty() || source_normals.size() != source.size() || target_normals.size() != target.size()) return 0.0;
  std::vector<std::size_t> usable;
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (source_normals[i].squaredNorm() > 0.5f) usable.push_back(i);
  }
  const auto subset = strided_subset(usable.size(), max_points);
  if (subset.empty()) return 0.0;
  const Eigen::Matrix3f R = T_target_source.linear().cast<float>();
  const Eigen::Vector3f t = T_target_source.translation().cast<float>();
  const float d2 = static_cast<float>(distance * distance);
  const auto min_cos = static_cast<float>(min_normal_cos);
  std::size_t hits = 0;
  for (std::size_t k : subset) {
    const std::size_t i = usable[k];
    std::uint32_t j = 0;
    float found = 0.0f;
    if (!target.nearest(R * source[i] + t, d2, j, found)) continue;
    if (target_normals[j].squaredNorm() > 0.5f && (R * source_normals[i]).dot(target_normals[j]) >= min_cos) ++hits;
  }
  return static_cast<double>(hits) / static_cast<double>(subset.size());
}

void judge_edge(OverlapEdge& edge, const OverlapConfig& config) {
  char buf[160];
  edge.accepted = false;
  if (!edge.icp.converged) {
    edge.reason = "ICP did not converge: " + edge.icp.message;
  } else if (edge.icp.overlap < config.min_overlap) {
    std::snprintf(buf, sizeof buf, "overlap %.3f below %.3f", edge.icp.overlap, config.min_overlap);
    edge.reason = buf;
  } else if (edge.icp.inliers < config.min_inliers) {
    edge.reason = "only " + std::to_string(edge.icp.inliers) + " inliers (need " + std::to_string(config.min_inliers) + ")";
  } else if (edge.icp.rmse > config.max_rmse_m) {
    std::snprintf(buf, sizeof buf, "RMSE %.1f mm above %.1f mm", edge.icp.rmse * 1e3, config.max_rmse_m * 1e3);
    edge.reason = buf;
  } else if (edge.free_space_violation > config.max_free_space_violation) {
    std::snprintf(buf, sizeof buf, "%.1f %% of the points the other scanner saw lie in its free space (limit %.1f %%)",
                  100.0 * edge.free_space_violation, 100.0 * config.max_free_space_violation);
    edge.reason = buf;
  } else {
    edge.accepted = true;
    edge.reason.clear();
  }
}

}  // namespace tlsbim::reg

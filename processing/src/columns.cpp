// Interior "free" columns (paper: "Modeling of interior columns", Fig. 7): the top slice of
// the room without its walls, floor and ceiling; connected components of its top view; a
// least-squares circle (Kasa) and rectangle per component, accepted by fit quality, and
// checked to stand the full height; extruded floor to ceiling.
#include "columns.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "tlsbim/common/log.hpp"
#include "tlsbim/processing/fitting.hpp"

namespace tlsbim::proc::detail {

std::vector<ColumnCandidate> find_column_candidates(const PointCloud& cloud, const std::vector<std::size_t>& slice,
                                                    const Grid& grid, const cv::Mat& room_mask, const StructureConfig& config) {
  std::vector<ColumnCandidate> out;
  if (slice.empty()) return out;
  cv::Mat occupied = cv::Mat::zeros(room_mask.size(), CV_8U);
  std::vector<std::pair<int, int>> pixel_of(slice.size());
  for (std::size_t k = 0; k < slice.size(); ++k) {
    const auto& p = cloud.points[slice[k]];
    int c = 0, r = 0;
    grid.to_pixel(p.x(), p.y(), c, r);
    pixel_of[k] = {c, r};
    occupied.at<std::uint8_t>(r, c) = 255;
  }
  cv::morphologyEx(occupied, occupied, cv::MORPH_CLOSE, cv::Mat::ones(3, 3, CV_8U));
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(occupied, labels, stats, centroids, 8, CV_32S);
  std::vector<std::vector<Eigen::Vector2d>> members(static_cast<std::size_t>(n));
  for (std::size_t k = 0; k < slice.size(); ++k) {
    const int l = labels.at<int>(pixel_of[k].second, pixel_of[k].first);
    if (l > 0) members[static_cast<std::size_t>(l)].push_back(cloud.points[slice[k]].head<2>().cast<double>());
  }
  for (int l = 1; l < n; ++l) {
    const double w = stats.at<int>(l, cv::CC_STAT_WIDTH) * grid.pixel, h = stats.at<int>(l, cv::CC_STAT_HEIGHT) * grid.pixel;
    spdlog::debug("top-slice component {}: {:.2f} x {:.2f} m", l, w, h);
    if (std::min(w, h) < config.column_min_size || std::max(w, h) > config.column_max_size) continue;
    const auto& pts = members[static_cast<std::size_t>(l)];
    if (pts.size() < 30) continue;

    // Mixed pixels trail behind the column's silhouette from every station: trim the points
    // farther than 3 robust sigmas (at least 1 cm) from the fit and refit, a few times.
    const auto trimmed = [&](auto fit_fn, auto residual_fn) {
      std::vector<Eigen::Vector2d> kept = pts;
      auto fit = fit_fn(kept);
      for (int iteration = 0; iteration < 4 && fit.ok; ++iteration) {
        std::vector<double> r;
        for (const auto& p : kept) r.push_back(std::abs(residual_fn(fit, p)));
        std::vector<double> sorted = r;
        std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
        const double limit = std::max(0.01, 3.0 * 1.4826 * sorted[sorted.size() / 2]);
        std::vector<Eigen::Vector2d> next;
        for (const auto& p : pts) {
          if (std::abs(residual_fn(fit, p)) < limit) next.push_back(p);
        }
        if (next.size() < 20) break;
        kept = std::move(next);
        fit = fit_fn(kept);
      }
      return std::make_pair(fit, static_cast<double>(kept.size()) / static_cast<double>(pts.size()));
    };
    const auto [circle, circle_share] = trimmed(fit_circle_kasa, [](const CircleFit& f, const Eigen::Vector2d& p) {
      return (p - f.center).norm() - f.radius;
    });
    const auto fit_rectangle_on_threads = [&config](const std::vector<Eigen::Vector2d>& p) { return fit_rectangle(p, config.threads); };
    const auto [rect, rect_share] = trimmed(fit_rectangle_on_threads, [](const RectangleFit& f, const Eigen::Vector2d& p) {
      const double cs = std::cos(f.yaw), sn = std::sin(f.yaw);
      const Eigen::Vector2d q = p - f.center;
      const Eigen::Vector2d uv(std::abs(cs * q.x() + sn * q.y()), std::abs(-sn * q.x() + cs * q.y()));
      return std::min(std::abs(uv.x() - 0.5 * f.size.x()) + std::max(0.0, uv.y() - 0.5 * f.size.y()),
                      std::abs(uv.y() - 0.5 * f.size.y()) + std::max(0.0, uv.x() - 0.5 * f.size.x()));
    });
    ColumnCandidate c;
    c.points = pts.size();
    const bool circle_ok = circle.ok && circle_share > 0.6 && circle.radius < config.column_max_size && circle.radius > 0.5 * config.column_min_size;
    const bool rect_ok = rect.ok && rect_share > 0.6 && rect.size.minCoeff() > config.column_min_size &&
                         rect.size.maxCoeff() < config.column_max_size && rect.size.maxCoeff() < 4.0 * rect.size.minCoeff();
    if (circle_ok && (!rect_ok || circle.rms <= rect.rms)) {
      c.shape = Column::Shape::circle;
      c.center = circle.center;
      c.radius = circle.radius;
      c.rms = circle.rms;
    } else if (rect_ok) {
      c.shape = Column::Shape::box;
      c.center = rect.center;
      c.size = rect.size;
      c.yaw = rect.yaw;
      c.rms = rect.rms;
    } else {
      continue;
    }
    spdlog::debug("column candidate at ({:.2f}, {:.2f}): {} points, circle rms {:.4f} ({:.0f} % kept), rectangle rms {:.4f} ({:.0f} % kept)",
                  c.center.x(), c.center.y(), pts.size(), circle.rms, 100 * circle_share, rect.rms, 100 * rect_share);
    if (c.rms > config.column_max_fit_rms) continue;
    out.push_back(c);
  }
  return out;
}

double distance_to_column(const ColumnCandidate& c, const Eigen::Vector2d& p) {
  if (c.shape == Column::Shape::circle) return std::abs((p - c.center).norm() - c.radius);
  const double cs = std::cos(c.yaw), sn = std::sin(c.yaw);
  const Eigen::Vector2d q = p - c.center;
  const Eigen::Vector2d uv(cs * q.x() + sn * q.y(), -sn * q.x() + cs * q.y());
  const Eigen::Vector2d half = 0.5 * c.size;
  const Eigen::Vector2d outside = (uv.cwiseAbs() - half).cwiseMax(0.0);
  if (outside.squaredNorm() > 0) return outside.norm();
  return std::min(half.x() - std::abs(uv.x()), half.y() - std::abs(uv.y()));
}

}  // namespace tlsbim::proc::detail

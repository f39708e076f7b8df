#include "tlsbim/furniture/leg_patterns.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace tlsbim::furn {
namespace {

using V2 = Eigen::Vector2d;

Eigen::Matrix2d rotation(double yaw) { return Eigen::Rotation2Dd(yaw).toRotationMatrix(); }

// Points into an image of `size` x `size` cells centred on `centre`, one pixel grown so that a
// sparse scan's points join (its spacing is up to two pixels).
cv::Mat raster(const std::vector<V2>& points, const V2& centre, int half, double pixel) {
  const int size = 2 * half + 1;
  cv::Mat image(size, size, CV_32F, cv::Scalar(0));
  for (const V2& p : points) {
    const int c = half + static_cast<int>(std::lround((p.x() - centre.x()) / pixel));
    const int r = half + static_cast<int>(std::lround((p.y() - centre.y()) / pixel));
    if (c >= 0 && r >= 0 && c < size && r < size) image.at<float>(r, c) = 1.0f;
  }
  cv::GaussianBlur(image, image, cv::Size(3, 3), 0.8);
  return image;
}

}  // namespace

std::vector<Spot> find_spots(const std::vector<V2>& points, double pixel, double max_extent) {
  std::vector<Spot> out;
  if (points.empty() || !(pixel > 0)) return out;
  V2 lo = points.front(), hi = lo;
  for (const V2& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  lo -= V2::Constant(2 * pixel);
  const int cols = static_cast<int>((hi.x() - lo.x()) / pixel) + 3, rows = static_cast<int>((hi.y() - lo.y()) / pixel) + 3;
  cv::Mat mask(rows, cols, CV_8U, cv::Scalar(0));
  const auto cell = [&](const V2& p) { return cv::Point(static_cast<int>((p.x() - lo.x()) / pixel), static_cast<int>((p.y() - lo.y()) / pixel)); };
  for (const V2& p : points) mask.at<std::uint8_t>(cell(p)) = 255;
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  cv::Mat labels;
  const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
  std::vector<std::vector<V2>> members(static_cast<std::size_t>(n));
  for (const V2& p : points) members[static_cast<std::size_t>(labels.at<int>(cell(p)))].push_back(p);
  for (std::size_t l = 1; l < members.size(); ++l) {
    std::vector<V2>& m = members[l];
    if (m.empty()) continue;
    // The middle 80 % of its points in x and in y: a leg's mixed pixels trail off its edges.
    std::vector<double> xs, ys;
    for (const V2& p : m) xs.push_back(p.x()), ys.push_back(p.y());
    std::sort(xs.begin(), xs.end());
    std::sort(ys.begin(), ys.end());
    const auto at = [](const std::vector<double>& v, double f) { return v[static_cast<std::size_t>(f * static_cast<double>(v.size() - 1))]; };
    const V2 low(at(xs, 0.1), at(ys, 0.1)), high(at(xs, 0.9), at(ys, 0.9));
    const double extent = (high - low).maxCoeff();
    if (extent > max_extent) continue;
    V2 sum = V2::Zero();
    std::size_t k = 0;
    for (const V2& p : m) {
      if ((p.array() >= low.array()).all() && (p.array() <= high.array()).all()) sum += p, ++k;
    }
    out.push_back({k > 0 ? V2(sum / static_cast<double>(k)) : V2(0.5 * (low + high)), extent, m.size()});
  }
  return out;
}

std::vector<PatternPose> match_leg_pattern(const std::vector<V2>& legs, const std::vector<Spot>& spots, double tolerance, int min_matched) {
  std::vector<PatternPose> found;
  const std::size_t n = legs.size();
  if (n < 2 || spots.size() < 2 || min_matched < 2) return found;
  double reach = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) reach = std::max(reach, (legs[j] - legs[i]).norm());
  }
  reach += tolerance;
  // Each spot's neighbours within the pattern's span: a chair's legs are among them.
  std::vector<std::vector<std::size_t>> near(spots.size());
  for (std::size_t a = 0; a < spots.size(); ++a) {
    for (std::size_t b = 0; b < spots.size(); ++b) {
      if ((spots[b].centre - spots[a].centre).norm() <= reach) near[a].push_back(b);
    }
  }
  for (std::size_t a = 0; a < spots.size(); ++a) {
    for (const std::size_t b : near[a]) {
      if (b == a) continue;
      const V2 ab = spots[b].centre - spots[a].centre;
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t j = 0; j < n; ++j) {
          if (i == j || std::abs((legs[j] - legs[i]).norm() - ab.norm()) > tolerance) continue;
          const V2 mij = legs[j] - legs[i];
          double yaw = std::atan2(ab.y(), ab.x()) - std::atan2(mij.y(), mij.x());
          V2 t = spots[a].centre - rotation(yaw) * legs[i];
          // The legs that then fall on a spot, each spot used once.
          std::vector<std::pair<std::size_t, std::size_t>> pairs;
          for (std::size_t k = 0; k < n; ++k) {
            const V2 q = rotation(yaw) * legs[k] + t;
            std::size_t best = spots.size();
            double best_d = tolerance;
            for (const std::size_t s : near[a]) {
              const double d = (spots[s].centre - q).norm();
              const bool used = std::any_of(pairs.begin(), pairs.end(), [&](const auto& p) { return p.second == s; });
              if (d <= best_d && !used) best = s, best_d = d;
            }
            if (best < spots.size()) pairs.emplace_back(k, best);
          }
          if (static_cast<int>(pairs.size()) < min_matched) continue;
          // Least squares over the matched legs (2D Procrustes).
          V2 mc = V2::Zero(), cc = V2::Zero();
          for (const auto& [k, s] : pairs) mc += legs[k], cc += spots[s].centre;
          mc /= static_cast<double>(pairs.size());
          cc /= static_cast<double>(pairs.size());
          Eigen::Matrix2d H = Eigen::Matrix2d::Zero();
          for (const auto& [k, s] : pairs) H += (legs[k] - mc) * (spots[s].centre - cc).transpose();
          yaw = std::atan2(H(0, 1) - H(1, 0), H(0, 0) + H(1, 1));
          t = cc - rotation(yaw) * mc;
          double sum = 0.0;
          for (const auto& [k, s] : pairs) sum += (rotation(yaw) * legs[k] + t - spots[s].centre).squaredNorm();
          found.push_back({t, yaw, static_cast<int>(pairs.size()), std::sqrt(sum / static_cast<double>(pairs.size()))});
        }
      }
    }
  }
  std::sort(found.begin(), found.end(), [](const PatternPose& x, const PatternPose& y) { return x.matched != y.matched ? x.matched > y.matched : x.score < y.score; });
  // One pose per place: a symmetric layout proposes each of its turns; the fit tells them apart.
  std::vector<PatternPose> distinct;
  for (const PatternPose& p : found) {
    const bool seen = std::any_of(distinct.begin(), distinct.end(), [&](const PatternPose& q) { return (q.centre - p.centre).norm() < 0.05; });
    if (!seen) distinct.push_back(p);
  }
  return distinct;
}

PatternPose match_star_pattern(const std::vector<V2>& model_points, const std::vector<V2>& cloud_points, const V2& around, double search_radius,
                               double pixel, int arms, double step_deg) {
  PatternPose best;
  best.centre = around;
  best.score = 1.0;
  if (model_points.empty() || cloud_points.empty() || arms < 1 || !(pixel > 0) || !(step_deg > 0)) return best;
  double radius = 0.0;
  for (const V2& p : model_points) radius = std::max(radius, p.norm());
  const int model_half = static_cast<int>(std::ceil(radius / pixel)) + 2;
  const int search_half = model_half + static_cast<int>(std::ceil(search_radius / pixel));
  const cv::Mat scene = raster(cloud_points, around, search_half, pixel);
  const double period = 2.0 * M_PI / arms;
  double best_correlation = -1.0;
  for (double yaw = 0.0; yaw < period - 1e-9; yaw += step_deg * M_PI / 180.0) {
    std::vector<V2> turned;
    turned.reserve(model_points.size());
    for (const V2& p : model_points) turned.push_back(rotation(yaw) * p);
    const cv::Mat pattern = raster(turned, V2::Zero(), model_half, pixel);
    cv::Mat correlation;
    cv::matchTemplate(scene, pattern, correlation, cv::TM_CCOEFF_NORMED);
    double max_value = 0.0;
    cv::Point at;
    cv::minMaxLoc(correlation, nullptr, &max_value, nullptr, &at);
    if (max_value > best_correlation) {
      best_correlation = max_value;
      // The pattern's centre cell sits model_half cells into the template.
      best.centre = around + pixel * V2(at.x + model_half - search_half, at.y + model_half - search_half);
      best.yaw = yaw;
    }
  }
  best.score = 1.0 - best_correlation;
  return best;
}

}  // namespace tlsbim::furn

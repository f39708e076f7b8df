// Initial walls from the top view (paper: "Wall segmentation", Fig. 5): the room boundary,
// a Hough transform on the dilated boundary image, and the boundary cut into runs, one per
// Hough line, in order around the room. Each run gives a wall hypothesis and its extent.
#include <opencv2/imgproc.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "structure_internal.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/processing/fitting.hpp"

namespace tlsbim::proc::detail {
namespace {

struct Line {
  double rho = 0.0, theta = 0.0;  // x cos(theta) + y sin(theta) = rho, in pixels
  double distance(const cv::Point& p) const { return std::abs(p.x * std::cos(theta) + p.y * std::sin(theta) - rho); }
};

bool similar(const Line& a, const Line& b, double max_angle, double max_rho) {
  double dtheta = std::abs(a.theta - b.theta);
  double drho = std::abs(a.rho - b.rho);
  if (dtheta > M_PI_2) {  // the same line near theta = 0 and theta = pi has opposite rho
    dtheta = M_PI - dtheta;
    drho = std::abs(a.rho + b.rho);
  }
  return dtheta < max_angle && drho < max_rho;
}

struct Run {
  int line = -1;
  std::vector<cv::Point> points;
};

}  // namespace

std::vector<WallCandidate> hough_wall_candidates(const RoomRegion& region, const Grid& grid, const StructureConfig& config) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(region.mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (contours.empty()) return {};
  const auto& contour = *std::max_element(contours.begin(), contours.end(),
                                          [](const auto& a, const auto& b) { return a.size() < b.size(); });
  cv::Mat boundary = cv::Mat::zeros(region.mask.size(), CV_8U);
  cv::polylines(boundary, contour, true, 255, 1);
  cv::dilate(boundary, boundary, cv::Mat::ones(3, 3, CV_8U));

  const double min_px = config.min_wall_length / grid.pixel;
  std::vector<cv::Vec2f> raw;
  cv::HoughLines(boundary, raw, 1.0, M_PI / 720.0, std::max(8, static_cast<int>(0.8 * min_px)));
  std::vector<Line> lines;  // strongest first (OpenCV sorts by votes); non-maximum suppression
  for (const auto& l : raw) {
    const Line candidate{l[0], l[1]};
    const bool duplicate = std::any_of(lines.begin(), lines.end(), [&](const Line& k) { return similar(k, candidate, 3.0 * M_PI / 180.0, 4.0); });
    if (!duplicate) lines.push_back(candidate);
    if (lines.size() >= 300) break;
  }
  if (lines.size() < 3) return {};

  // Sequential Hough: the strongest line claims the unclaimed boundary pixels near it, in
  // stretches at least 60 % of the shortest wall long; then the next line, and so on.
  const std::size_t m = contour.size();
  std::vector<int> label(m, -1);
  const int max_gap = 3;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    std::vector<char> near(m, 0);
    bool any = false;
    for (std::size_t i = 0; i < m; ++i) {
      near[i] = label[i] < 0 && lines[k].distance(contour[i]) <= 1.5;
      any = any || near[i];
    }
    if (!any) continue;
    // Stretches of near pixels along the (cyclic) contour, bridging gaps of a few pixels.
    std::size_t begin = 0;
    while (begin < m && near[begin]) ++begin;  // start outside a stretch
    if (begin == m) begin = 0;
    std::size_t i = 0;
    while (i < m) {
      const std::size_t a = (begin + i) % m;
      if (!near[a]) {
        ++i;
        continue;
      }
      std::size_t j = i, last = i;
      int gap = 0;
      while (j < m && gap <= max_gap) {
        if (near[(begin + j) % m]) {
          last = j;
          gap = 0;
        } else {
          ++gap;
        }
        ++j;
      }
      if (static_cast<double>(last - i + 1) >= 0.6 * min_px) {
        for (std::size_t t = i; t <= last; ++t) {
          const std::size_t idx = (begin + t) % m;
          if (label[idx] < 0) label[idx] = static_cast<int>(k);
        }
      }
      i = last + 1;
    }
  }
  // Start the walk at a label change so that no run wraps around.
  std::size_t start = 0;
  for (std::size_t i = 0; i < contour.size(); ++i) {
    if (label[i] != label[(i + contour.size() - 1) % contour.size()]) {
      start = i;
      break;
    }
  }
  std::vector<Run> runs;
  for (std::size_t k = 0; k < contour.size(); ++k) {
    const std::size_t i = (start + k) % contour.size();
    if (runs.empty() || runs.back().line != label[i]) runs.push_back({label[i], {}});
    runs.back().points.push_back(contour[i]);
  }
  spdlog::debug("top view: {} raw runs, {} unlabelled pixels", runs.size(), std::count(label.begin(), label.end(), -1));
  // Drop unlabelled and short runs, then merge neighbours that ended up on the same line.
  const auto short_run = [&](const Run& r) { return r.line < 0 || static_cast<double>(r.points.size()) < 0.3 * min_px; };
  runs.erase(std::remove_if(runs.begin(), runs.end(), short_run), runs.end());
  for (bool merged = true; merged && runs.size() > 1;) {
    merged = false;
    for (std::size_t i = 0; i < runs.size() && runs.size() > 1; ++i) {
      Run& a = runs[i];
      Run& b = runs[(i + 1) % runs.size()];
      if (&a != &b && (a.line == b.line || similar(lines[static_cast<std::size_t>(a.line)], lines[static_cast<std::size_t>(b.line)], 2.0 * M_PI / 180.0, 3.0))) {
        a.points.insert(a.points.end(), b.points.begin(), b.points.end());
        runs.erase(runs.begin() + static_cast<std::ptrdiff_t>((i + 1) % runs.size()));
        merged = true;
        break;
      }
    }
  }
  spdlog::debug("top view: {} boundary pixels, {} Hough lines, {} runs", contour.size(), lines.size(), runs.size());
  if (runs.size() < 3) return {};

  // Each run: a line fitted to its boundary pixels in world coordinates; consecutive runs
  // on one line (a wall the Hough lines split) are merged.
  const auto fit_run = [&](const Run& run) {
    WallCandidate w;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : run.points) mean += grid.centre(p.x, p.y);
    mean /= static_cast<double>(run.points.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto& p : run.points) {
      const Eigen::Vector2d q = grid.centre(p.x, p.y) - mean;
      cov += q * q.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    Eigen::Vector2d dir = eig.eigenvectors().col(1);
    const Eigen::Vector2d first = grid.centre(run.points.front().x, run.points.front().y);
    const Eigen::Vector2d last = grid.centre(run.points.back().x, run.points.back().y);
    if (dir.dot(last - first) < 0) dir = -dir;
    w.point = mean;
    w.direction = dir;
    w.u0 = (first - mean).dot(dir);
    w.u1 = (last - mean).dot(dir);
    return w;
  };
  // Two consecutive runs are one wall when one line fits the pixels of both: their median
  // distance to the line through their union within 1.5 pixels (a raster step, a ragged
  // boundary of sparse data), and each run's own median within it too (a step of a wall
  // a few pixels deep, a pilaster, stays two walls). The union's line must also run along each
  // run of 20 pixels or more (whose direction the raster pins to 4 deg), within 1.5 pixels over
  // the run's length: two long runs a step apart fit one line tilted across the step as
  // closely (a wall stepping out 0.10 m half way along its 4 m, merged into one line 2.2 deg
  // askew). Shorter runs are a ragged boundary's (a corner 6 m away at 1 deg steps).
  const auto collinear = [&](std::size_t i, std::size_t j, const std::vector<WallCandidate>&) {
    Run both = runs[i];
    both.points.insert(both.points.end(), runs[j].points.begin(), runs[j].points.end());
    const WallCandidate line = fit_run(both);
    const Eigen::Vector2d n(-line.direction.y(), line.direction.x());
    for (const Run* run : {&runs[i], &runs[j]}) {
      std::vector<double> d;
      for (const auto& p : run->points) d.push_back(std::abs(n.dot(grid.centre(p.x, p.y) - line.point)));
      std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
      if (d[d.size() / 2] >= 1.5 * grid.pixel) return false;
      const WallCandidate own = fit_run(*run);
      const double own_length = own.u1 - own.u0;
      const double askew = std::acos(std::min(1.0, std::abs(own.direction.dot(line.direction))));
      if (own_length >= 20.0 * grid.pixel && askew > std::atan2(1.5 * grid.pixel, own_length)) return false;
    }
    return true;
  };
  std::vector<WallCandidate> walls;
  for (const Run& run : runs) walls.push_back(fit_run(run));
  const auto log_walls = [&](const char* stage) {
    for (const WallCandidate& w : walls) {
      const Eigen::Vector2d a = w.point + w.u0 * w.direction, b = w.point + w.u1 * w.direction;
      spdlog::debug("top view {}: ({:.2f}, {:.2f}) -> ({:.2f}, {:.2f})", stage, a.x(), a.y(), b.x(), b.y());
    }
  };
  log_walls("run");
  const auto merge_collinear = [&] {
    for (bool merged = true; merged && runs.size() > 3;) {
      merged = false;
      for (std::size_t i = 0; i < runs.size(); ++i) {
        const std::size_t j = (i + 1) % runs.size();
        if (!collinear(i, j, walls)) continue;
        runs[i].points.insert(runs[i].points.end(), runs[j].points.begin(), runs[j].points.end());
        walls[i] = fit_run(runs[i]);
        runs.erase(runs.begin() + static_cast<std::ptrdiff_t>(j));
        walls.erase(walls.begin() + static_cast<std::ptrdiff_t>(j));
        merged = true;
        break;
      }
    }
  };
  merge_collinear();
  // A run shorter than half the shortest wall is a spur of the raster (a T-junction of walls
  // at ceiling height, a ragged corner of sparse data), not a wall: dropped, and its
  // neighbours merged when they are one line; a real short wall between two parallel ones
  // comes back as a step below.
  bool dropped = false;
  for (std::size_t i = 0; i < runs.size() && runs.size() > 3;) {
    if (walls[i].u1 - walls[i].u0 < 0.5 * config.min_wall_length) {
      runs.erase(runs.begin() + static_cast<std::ptrdiff_t>(i));
      walls.erase(walls.begin() + static_cast<std::ptrdiff_t>(i));
      dropped = true;
    } else {
      ++i;
    }
  }
  if (dropped) merge_collinear();
  // A short run (under the shortest wall) between two runs that are one line is where another
  // wall meets that line (a T-junction at ceiling height): it goes, and the line is one wall.
  for (bool removed = true; removed && runs.size() > 3;) {
    removed = false;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const std::size_t before = (i + runs.size() - 1) % runs.size(), after = (i + 1) % runs.size();
      if (walls[i].u1 - walls[i].u0 >= config.min_wall_length || !collinear(before, after, walls)) continue;
      runs.erase(runs.begin() + static_cast<std::ptrdiff_t>(i));
      walls.erase(walls.begin() + static_cast<std::ptrdiff_t>(i));
      merge_collinear();
      removed = true;
      break;
    }
  }
  log_walls("merged");
  if (walls.size() < 3) return {};
  // Orientation: counter-clockwise in world coordinates, so that the room is on the left.
  double area = 0.0;
  for (std::size_t i = 0; i < contour.size(); ++i) {
    const auto a = grid.centre(contour[i].x, contour[i].y);
    const auto b = grid.centre(contour[(i + 1) % contour.size()].x, contour[(i + 1) % contour.size()].y);
    area += a.x() * b.y() - a.y() * b.x();
  }
  if (area < 0) {
    std::reverse(walls.begin(), walls.end());
    for (auto& w : walls) {
      w.direction = -w.direction;
      std::swap(w.u0, w.u1);
      w.u0 = -w.u0;
      w.u1 = -w.u1;
    }
  }
  for (auto& w : walls) w.inward = {-w.direction.y(), w.direction.x()};
  // Two consecutive walls that run parallel less than a step apart are one wall the raster
  // split (a bump where another wall meets it, a ragged stretch of sparse data): the shorter
  // one goes, the longer one's line stands for both.
  for (bool removed = true; removed && walls.size() > 3;) {
    removed = false;
    for (std::size_t i = 0; i < walls.size(); ++i) {
      const std::size_t j = (i + 1) % walls.size();
      const WallCandidate& a = walls[i];
      const WallCandidate& b = walls[j];
      if (a.direction.dot(b.direction) < std::cos(5.0 * M_PI / 180.0)) continue;
      if (std::abs((b.point - a.point).dot(a.inward)) >= 3.0 * grid.pixel) continue;
      walls.erase(walls.begin() + static_cast<std::ptrdiff_t>(a.u1 - a.u0 < b.u1 - b.u0 ? i : j));
      removed = true;
      break;
    }
  }
  // Two consecutive walls that run parallel, a step apart, meet through a wall too short for
  // the Hough lines (the side of a shallow pilaster or niche): it is put in between, across
  // the step, where one run ends and the next begins. Parallel within 5 deg, or within what
  // the raster lets the shorter run's direction stray (three pixels over its length: a
  // pilaster's 0.48 m front on 2.2 cm pixels came out 5.3 deg off, and its sides were lost).
  std::vector<WallCandidate> stepped;
  for (std::size_t i = 0; i < walls.size(); ++i) {
    stepped.push_back(walls[i]);
    const WallCandidate& a = walls[i];
    const WallCandidate& b = walls[(i + 1) % walls.size()];
    const double shorter = std::min(a.u1 - a.u0, b.u1 - b.u0);
    const double parallel_tolerance = std::max(5.0 * M_PI / 180.0, std::atan2(3.0 * grid.pixel, shorter));
    if (std::abs(a.direction.dot(b.direction)) < std::cos(parallel_tolerance) || a.direction.dot(b.direction) < 0.0) continue;
    const Eigen::Vector2d end_a = a.point + a.u1 * a.direction, start_b = b.point + b.u0 * b.direction;
    const double step = (start_b - a.point).dot(a.inward);  // b's line relative to a's, positive into the room
    if (std::abs(step) < 3.0 * grid.pixel) continue;
    WallCandidate across;
    const Eigen::Vector2d foot_a = end_a, foot_b = start_b - (start_b - end_a).dot(a.direction) * a.direction;
    across.direction = step > 0 ? a.inward : Eigen::Vector2d(-a.inward);
    across.point = 0.5 * (foot_a + foot_b) + 0.5 * (start_b - end_a).dot(a.direction) * a.direction;
    across.u0 = -0.5 * std::abs(step);
    across.u1 = 0.5 * std::abs(step);
    across.inward = {-across.direction.y(), across.direction.x()};
    across.step = true;
    spdlog::debug("top view: a {:.2f} m step between two parallel walls at ({:.2f}, {:.2f}): a short wall across it", std::abs(step),
                  across.point.x(), across.point.y());
    stepped.push_back(across);
  }
  return stepped;
}

}  // namespace tlsbim::proc::detail

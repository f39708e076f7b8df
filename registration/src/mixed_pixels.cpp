#include "tlsbim/registration/mixed_pixels.hpp"

#include <algorithm>
#include <numeric>
#include <cmath>
#include <cstdint>

#include "tlsbim/common/parallel.hpp"

namespace tlsbim::reg {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::size_t kMinPerWorker = 65536;  // points: a thread start costs more than fewer

double median(std::vector<double>& v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a <= -kPi) a += 2 * kPi;
  return a;
}

}  // namespace

MixedPixels find_mixed_pixels(const std::vector<Eigen::Vector3f>& points, const SurfaceStatistics& stats, const MixedPixelConfig& config) {
  MixedPixels out;
  const std::size_t n = points.size();
  out.mixed.assign(n, 0);
  if (n < 1000 || !(stats.angular_step_rad > 0.0)) {
    out.note = "too few points or no measured angular step to put the scan on its grid";
    return out;
  }
  std::vector<double> az(n), el(n), range(n);
  parallel_for(n, config.threads, [&](std::size_t begin, std::size_t end, std::size_t) {
    for (std::size_t i = begin; i < end; ++i) {
      const Eigen::Vector3d p = points[i].cast<double>();
      range[i] = p.norm();
      az[i] = std::atan2(p.y(), p.x());
      el[i] = range[i] > 0.0 ? std::asin(std::clamp(p.z() / range[i], -1.0, 1.0)) : 0.0;
    }
  }, kMinPerWorker);
  // The steps from the scanner's own order: consecutive points of a row differ by one
  // vertical step; a row's first point follows the last of the previous one by one
  // horizontal step (and the whole field of view back in elevation).
  const double approx = stats.angular_step_rad;
  std::vector<double> dv, dh;
  double row_start_az = az[0];
  for (std::size_t i = 1; i < n; ++i) {
    if (!(range[i] > 0.0) || !(range[i - 1] > 0.0)) continue;
    const double da = std::abs(wrap(az[i] - az[i - 1])), de = el[i] - el[i - 1];
    if (da < 0.3 * approx && std::abs(de) > 0.5 * approx && std::abs(de) < 1.5 * approx) dv.push_back(std::abs(de));
    // A new row starts low in the field of view, where the azimuth is well defined (the last
    // sample of a row may be at the zenith, where it is not).
    if (-de > 10.0 * approx) {
      const double step = std::abs(wrap(az[i] - row_start_az));
      if (step > 0.5 * approx && step < 1.5 * approx) dh.push_back(step);
      row_start_az = az[i];
    }
  }
  if (dv.size() < n / 4 || dh.size() < 30) {
    out.note = "the points are not in the scanner's row order; mixed pixels not filtered";
    return out;
  }
  const double sv = median(dv), sh = median(dh);
  out.vertical_step_rad = sv;
  out.horizontal_step_rad = sh;
  const double el0 = *std::min_element(el.begin(), el.end());
  const double el1 = *std::max_element(el.begin(), el.end());
  const double az0 = az[0];
  const int rows = std::max(1, static_cast<int>(std::lround(2 * kPi / sh)));
  const int cols = static_cast<int>(std::lround((el1 - el0) / sv)) + 1;
  if (static_cast<double>(rows) * cols > 400e6) {
    out.note = "the angular grid would be too large";
    return out;
  }
  std::vector<std::int32_t> grid(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols), -1);
  std::size_t collisions = 0;
  std::vector<std::int32_t> row_of(n), col_of(n);
  for (std::size_t i = 0; i < n; ++i) {
    int r = static_cast<int>(std::lround(wrap(az[i] - az0) / sh));
    r = ((r % rows) + rows) % rows;
    const int c = static_cast<int>(std::lround((el[i] - el0) / sv));
    row_of[i] = r;
    col_of[i] = c;
    if (c < 0 || c >= cols) continue;
    std::int32_t& cell = grid[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c)];
    if (cell >= 0) ++collisions;
    else cell = static_cast<std::int32_t>(i);
  }
  if (static_cast<double>(collisions) > config.max_collisions * static_cast<double>(n)) {
    out.note = "the points do not fit one angular grid (" + std::to_string(collisions) + " share a cell); mixed pixels not filtered";
    return out;
  }
  out.organised = true;
  const auto at = [&](int r, int c) -> std::int32_t {
    if (c < 0 || c >= cols) return -1;
    r = ((r % rows) + rows) % rows;
    return grid[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c)];
  };
  // The neighbours of a point on one side: the first two samples there that are not already
  // found mixed (a mixed pixel is a hole in the surface, not part of it), within three steps.
  const auto side = [&](int r, int c, int dr, int dc, std::int32_t& first, std::int32_t& second) {
    first = second = -1;
    for (int step = 1; step <= 3 && second < 0; ++step) {
      const std::int32_t k = at(r + step * dr, c + step * dc);
      if (k < 0 || out.mixed[static_cast<std::size_t>(k)] != 0) continue;
      (first < 0 ? first : second) = k;
    }
  };
  // Inside a depth jump along one direction: between the neighbours on its two sides, which
  // are a jump apart, off both by more than the noise, and not on a plane through them (a
  // surface at grazing incidence steps through its samples: along a scan line the inverse
  // range of a plane, (n . u(theta)) / d, is a sinusoid in the angle, locally a line). On a
  // plane the point lies on the line of its two neighbours' inverse ranges, and so do the
  // next samples out on both sides; a mixed pixel near the middle of a jump does not pass that.
  const auto inside_jump = [&](std::size_t i, std::int32_t a, std::int32_t b, std::int32_t a2, std::int32_t b2, double sigma) {
    if (a < 0 || b < 0) return false;
    const double ra = range[static_cast<std::size_t>(a)], rb = range[static_cast<std::size_t>(b)], r = range[i];
    const double margin = config.continuity_sigmas * sigma * std::sqrt(2.0);
    if (!(std::abs(ra - rb) > config.min_jump_m && r > std::min(ra, rb) + margin && r < std::max(ra, rb) - margin)) return false;
    const double tol = config.continuity_sigmas * sigma * std::sqrt(1.5);
    if (std::abs(r - 2.0 / (1.0 / ra + 1.0 / rb)) > tol) return true;
    // Near the middle: on a plane only if a sample beyond continues the line too. One side
    // is enough: four samples on one line of inverse ranges are a plane, and a narrow face at
    // grazing incidence (a pilaster's 0.5 m front at 73 deg and 1 deg steps: four columns) has
    // no sample beyond its second column on one side or the other; a mixed pixel that sits on
    // its neighbours' line by chance is off the line on both sides, where each neighbour
    // continues its own surface.
    const double q = 1.0 / r, qa = 1.0 / ra, qb = 1.0 / rb;
    const auto continues_line = [&](std::int32_t outer, double q_near) {
      const double predicted = 2.0 * q_near - q;
      return predicted > 0.0 && std::abs(range[static_cast<std::size_t>(outer)] - 1.0 / predicted) <= tol * std::sqrt(6.0);
    };
    // A side with no sample beyond is no evidence either way: with none on both, a plane.
    const bool a_continues = a2 >= 0 && continues_line(a2, qa), b_continues = b2 >= 0 && continues_line(b2, qb);
    if (a2 < 0 && b2 < 0) return false;
    return !(a_continues || b_continues);
  };
  // One side supports a point when its nearer neighbour's range (a surface seen head on), or
  // the line of its two neighbours' inverse ranges extended (a plane at any incidence), predicts the point's
  // range within continuity_sigmas of the prediction's noise (sqrt(2) and sqrt(6) sigmas: two
  // and three ranges), and that neighbour is not itself inside a jump (two adjacent mixed
  // pixels at similar depths would support each other).
  std::vector<char> inside(n, 0);
  const auto supports = [&](std::size_t i, std::int32_t near1, std::int32_t near2, double sigma) {
    if (near1 < 0 || inside[static_cast<std::size_t>(near1)] != 0) return false;
    const double k = config.continuity_sigmas * sigma, r = range[i], r1 = range[static_cast<std::size_t>(near1)];
    if (std::abs(r - r1) <= k * std::sqrt(2.0)) return true;
    if (near2 < 0) return false;
    const double q = 2.0 / r1 - 1.0 / range[static_cast<std::size_t>(near2)];  // 1/r of a plane is linear in the angle
    return q > 0.0 && std::abs(r - 1.0 / q) <= k * std::sqrt(6.0);
  };
  // Mixed pixels come in runs along an edge, each a neighbour of the next: further passes
  // judge again, without the neighbours found mixed, the points whose judgement can change:
  // those within three steps of a new mixed pixel along a row or column (their sides change),
  // and those within three steps of these (the `inside` of a side's neighbour changes).
  struct Sides {
    std::int32_t b1, b2, a1, a2, l1, l2, r1, r2;
  };
  std::vector<Sides> sides(n);
  const auto judge_sides = [&](std::size_t i) {
    inside[i] = 0;
    if (out.mixed[i] != 0) return;
    const int r = row_of[i], c = col_of[i];
    if (c < 0 || c >= cols || at(r, c) != static_cast<std::int32_t>(i)) return;
    Sides& sd = sides[i];
    side(r, c, 0, -1, sd.b1, sd.b2);
    side(r, c, 0, 1, sd.a1, sd.a2);
    side(r, c, -1, 0, sd.l1, sd.l2);
    side(r, c, 1, 0, sd.r1, sd.r2);
    const double sigma = std::max(stats.range_noise_at(range[i]), 1e-4);
    if (inside_jump(i, sd.b1, sd.a1, sd.b2, sd.a2, sigma) || inside_jump(i, sd.l1, sd.r1, sd.l2, sd.r2, sigma)) inside[i] = 1;
  };
  // The points within three steps along a row or column of `from` (and `from` itself), once each.
  std::vector<char> marked(n, 0);
  const auto around = [&](const std::vector<std::size_t>& from) {
    std::vector<std::size_t> near;
    const auto mark = [&](std::int32_t k) {
      if (k >= 0 && marked[static_cast<std::size_t>(k)] == 0) {
        marked[static_cast<std::size_t>(k)] = 1;
        near.push_back(static_cast<std::size_t>(k));
      }
    };
    for (std::size_t i : from) {
      const int r = row_of[i], c = col_of[i];
      mark(static_cast<std::int32_t>(i));
      for (int step = 1; step <= 3; ++step) {
        mark(at(r + step, c));
        mark(at(r - step, c));
        mark(at(r, c + step));
        mark(at(r, c - step));
      }
    }
    for (std::size_t k : near) marked[k] = 0;
    return near;
  };
  std::vector<std::size_t> to_judge(n);
  std::iota(to_judge.begin(), to_judge.end(), std::size_t{0});
  // Every point's first judgement reads only the grid (nothing is mixed yet), and each pass's
  // verdicts read only the previous pass: both split over the threads, the points found
  // gathered in their order, so any thread count finds the same.
  parallel_for(n, config.threads, [&](std::size_t begin, std::size_t end, std::size_t) {
    for (std::size_t i = begin; i < end; ++i) judge_sides(i);
  }, kMinPerWorker);
  for (int pass = 0; pass < 3; ++pass) {
    std::vector<std::vector<std::size_t>> found_by_worker(worker_count(to_judge.size(), config.threads, kMinPerWorker));
    parallel_for(to_judge.size(), config.threads, [&](std::size_t begin, std::size_t end, std::size_t worker) {
      for (std::size_t k = begin; k < end; ++k) {
        const std::size_t i = to_judge[k];
        if (inside[i] == 0 || out.mixed[i] != 0) continue;
        const Sides& sd = sides[i];
        const double sigma = std::max(stats.range_noise_at(range[i]), 1e-4);
        if (supports(i, sd.b1, sd.b2, sigma) || supports(i, sd.a1, sd.a2, sigma) || supports(i, sd.l1, sd.l2, sigma) ||
            supports(i, sd.r1, sd.r2, sigma)) {
          continue;
        }
        found_by_worker[worker].push_back(i);
      }
    }, kMinPerWorker);
    std::vector<std::size_t> found;
    for (const auto& part : found_by_worker) found.insert(found.end(), part.begin(), part.end());
    for (std::size_t i : found) out.mixed[i] = 1;
    out.count += found.size();
    if (found.empty() || pass == 2) break;
    const std::vector<std::size_t> changed = around(found);
    for (std::size_t i : changed) judge_sides(i);
    to_judge = around(changed);
  }
  return out;
}

}  // namespace tlsbim::reg

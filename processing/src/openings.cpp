// Wall openings: the wall image (seed 002, Fig. 8a), ray-traced occupied / empty / occluded
// labels (seed 004, Fig. 2), empty regions whose sides carry a molding or recess signature
// (seed 002, Fig. 9 and 10), and their classification.
#include "tlsbim/processing/openings.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>

#include "tlsbim/common/log.hpp"
#include "tlsbim/common/parallel.hpp"
#include "tlsbim/processing/brep.hpp"

namespace tlsbim::proc {
namespace {

using V3 = Eigen::Vector3d;

// A station stands in front of a wall when it is this far on the room's side of its plane.
constexpr double kStationInFront = 0.10;
// The scanner cannot look lower than this below the horizon (tripod and platform).
constexpr double kMinElevationDeg = -60.0;
// Slices across an edge for its position and signature: this high (or wide) ...
constexpr double kSliceLength = 0.03;
// ... over the middle of the side (its ends meet the other sides' moldings).
constexpr double kSideMiddle = 0.8;
// The profile across an edge reaches this far out from it (a molding is narrower).
constexpr double kProfileReach = 0.15;
constexpr double kProfileBin = 0.01;
// An open leaf: points in front of the wall on a vertical plane through a hinge.
constexpr double kLeafMinDistance = 0.15;
constexpr double kLeafAngleTolerance = 0.06;  // rad
constexpr double kWallBelowShare = 0.8;
constexpr double kHingeStep = 0.02;             // hinge positions tried around a side ...
constexpr int kHingeSteps = 5;                  // ... this many steps either way
// A wall's neighbourhood reaches this far in front of it: an open leaf is narrower.
constexpr double kNearFront = 1.2;
// Points this far in front of a wall still belong to its cell's vote (curtains, furniture).
constexpr double kFrontReach = 0.30;
// A reveal is looked for this far behind the face (walls are thicker; a room behind is further).
constexpr double kRevealDepth = 0.06;
constexpr int kMinRevealPoints = 6;
constexpr std::size_t kMinJambPoints = 10;
// The pocket an opening makes in a wall whose thickness nobody measured (seen from one side).
constexpr double kSingleSidedPocket = 0.10;
// Floor and ceiling bands of the wall image: their points are the slabs, not the wall.
constexpr double kSlabBand = 0.02;

struct WallFrame {
  Eigen::Vector2d start{0, 0}, dir{1, 0}, normal{0, 1};
  double d = 0.0;        // w = normal . xy + d
  double floor_z = 0.0;  // the room's floor at the wall's middle
  double width = 0.0, height = 0.0;

  double u(const Eigen::Vector3f& p) const { return dir.dot(p.head<2>().cast<double>() - start); }
  double v(const Eigen::Vector3f& p) const { return static_cast<double>(p.z()) - floor_z; }
  double w(const Eigen::Vector3f& p) const { return normal.dot(p.head<2>().cast<double>()) + d; }
  double w(const V3& p) const { return normal.dot(p.head<2>()) + d; }
  V3 at(double u_, double v_, double w_) const {
    const Eigen::Vector2d xy = start + u_ * dir + w_ * normal;
    return {xy.x(), xy.y(), floor_z + v_};
  }
};

WallFrame frame_of(const BuildingModel& model, const Wall& wall) {
  WallFrame f;
  f.start = wall.start;
  f.width = (wall.end - wall.start).norm();
  f.dir = f.width > 0 ? Eigen::Vector2d((wall.end - wall.start) / f.width) : Eigen::Vector2d(1, 0);
  f.normal = wall.plane.head<2>().normalized();
  f.d = wall.plane.w() / wall.plane.head<2>().norm();
  f.height = wall.height;
  for (const Room& r : model.rooms) {
    if (r.id == wall.room) f.floor_z = z_on(r.floor_plane, 0.5 * (wall.start + wall.end));
  }
  return f;
}

// Point indices bucketed on a horizontal grid, so that each wall reads only its neighbourhood.
struct Buckets {
  Eigen::Vector2d origin{0, 0};
  double size = 0.5;
  int cols = 0, rows = 0;
  std::vector<std::uint32_t> offsets, order;

  Buckets(const PointCloud& cloud, double bucket) : size(bucket) {
    Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
    for (const auto& p : cloud.points) {
      lo = lo.cwiseMin(p.head<2>().cast<double>());
      hi = hi.cwiseMax(p.head<2>().cast<double>());
    }
    if (cloud.empty()) return;
    origin = lo;
    cols = static_cast<int>((hi.x() - lo.x()) / size) + 1;
    rows = static_cast<int>((hi.y() - lo.y()) / size) + 1;
    offsets.assign(static_cast<std::size_t>(cols * rows) + 1, 0);
    std::vector<std::uint32_t> cell(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      cell[i] = static_cast<std::uint32_t>(index(cloud.points[i].x(), cloud.points[i].y()));
      ++offsets[cell[i] + 1];
    }
    for (std::size_t k = 1; k < offsets.size(); ++k) offsets[k] += offsets[k - 1];
    order.resize(cloud.size());
    std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
    for (std::size_t i = 0; i < cloud.size(); ++i) order[fill[cell[i]]++] = static_cast<std::uint32_t>(i);
  }
  int index(double x, double y) const {
    const int c = std::clamp(static_cast<int>((x - origin.x()) / size), 0, cols - 1);
    const int r = std::clamp(static_cast<int>((y - origin.y()) / size), 0, rows - 1);
    return r * cols + c;
  }
  template <class F>
  void visit(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, F&& f) const {
    if (cols == 0) return;
    const int c0 = index(lo.x(), lo.y()) % cols, r0 = index(lo.x(), lo.y()) / cols;
    const int c1 = index(hi.x(), hi.y()) % cols, r1 = index(hi.x(), hi.y()) / cols;
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const auto k = static_cast<std::size_t>(r * cols + c);
        for (std::uint32_t j = offsets[k]; j < offsets[k + 1]; ++j) f(order[j]);
      }
    }
  }
};

// What one wall's neighbourhood holds, in wall coordinates.
struct WallPoints {
  std::vector<Eigen::Vector3d> near;       // (u, v, w) within the wall's slab, front and back
  const std::vector<Eigen::Vector3d>* occluders = nullptr;  // the room's voxel centres (world), shared by its walls
};

struct Candidate {
  double u0, u1, v0, v1;
  bool hidden_left = false, hidden_right = false, hidden_top = false, hidden_bottom = false;
  double empty_share = 0.0, occluded_share = 0.0;
};

struct Scales {
  double cell = 0.01;
  double band = 0.01;     // |w| of the wall's own points
  double voxel = 0.03;    // occluder voxels
  double sigma = 0.002;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// The standard deviation the median absolute deviation about `centre` implies (1.4826 MAD).
double robust_scatter(const std::vector<double>& values, double centre) {
  std::vector<double> deviation;
  deviation.reserve(values.size());
  for (double x : values) deviation.push_back(std::abs(x - centre));
  return 1.4826 * median(std::move(deviation));
}

// The occluders of a room: voxel centres of the points above the floor band and below the
// ceiling band inside the room's bounding box (everything that can stand between a station
// and a wall of the room).
std::vector<V3> room_occluders(const PointCloud& cloud, const Buckets& buckets, const Room& room, double voxel) {
  Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
  for (const auto& p : room.outline) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  std::vector<std::uint64_t> keys;
  const auto key = [&](const Eigen::Vector3f& p) {
    const auto ix = static_cast<std::uint64_t>(std::floor((p.x() - lo.x()) / voxel) + 1);
    const auto iy = static_cast<std::uint64_t>(std::floor((p.y() - lo.y()) / voxel) + 1);
    const auto iz = static_cast<std::uint64_t>(std::floor((p.z() - room.floor_z) / voxel) + 1024);
    return (ix << 42) | (iy << 21) | iz;
  };
  buckets.visit(lo, hi, [&](std::uint32_t i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (p.x() < lo.x() || p.y() < lo.y() || p.x() > hi.x() || p.y() > hi.y()) return;
    const double up = static_cast<double>(p.z()) - z_on(room.floor_plane, p.head<2>().cast<double>());
    const double down = z_on(room.ceiling_plane, p.head<2>().cast<double>()) - static_cast<double>(p.z());
    if (up < kSlabBand || down < kSlabBand) return;
    keys.push_back(key(p));
  });
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  std::vector<V3> centres;
  centres.reserve(keys.size());
  const std::uint64_t mask = (std::uint64_t{1} << 21) - 1;
  for (const std::uint64_t k : keys) {
    const double ix = static_cast<double>(k >> 42) - 1, iy = static_cast<double>((k >> 21) & mask) - 1;
    const double iz = static_cast<double>(k & mask) - 1024;
    centres.emplace_back(lo.x() + (ix + 0.5) * voxel, lo.y() + (iy + 0.5) * voxel, room.floor_z + (iz + 0.5) * voxel);
  }
  return centres;
}

// Labels of one wall's image (seed 004): occupied where the wall's points are, empty where a
// station's ray reached the plane unobstructed but found no wall, occluded where every
// station's ray was blocked in front of it, unseen where no station looks at it.
WallImage label_wall(const Wall& wall, const WallFrame& f, const WallPoints& pts, const std::vector<V3>& stations,
                     const Scales& s, double molding_max_depth) {
  WallImage img;
  img.wall = wall.id;
  img.cell = s.cell;
  img.cols = std::max(1, static_cast<int>(std::ceil(f.width / s.cell)));
  img.rows = std::max(1, static_cast<int>(std::ceil(f.height / s.cell)));
  const auto n = static_cast<std::size_t>(img.cols * img.rows);
  // A cell is wall where most of the points in front of the plane (up to kFrontReach) lie on
  // it or on a molding: a curtain's folds, noisy enough to reach the molding band, are not.
  std::vector<std::int32_t> on_wall(n, 0), in_front(n, 0);
  for (const auto& p : pts.near) {
    if (p.z() < -s.band || p.z() > kFrontReach) continue;
    if (p.y() < kSlabBand || p.y() > f.height - kSlabBand) continue;
    const int c = static_cast<int>(std::floor(p.x() / s.cell)), r = static_cast<int>(std::floor(p.y() / s.cell));
    if (c < 0 || r < 0 || c >= img.cols || r >= img.rows) continue;
    const auto k = static_cast<std::size_t>(r * img.cols + c);
    ++in_front[k];
    on_wall[k] += p.z() <= molding_max_depth;
  }
  cv::Mat occupied(img.rows, img.cols, CV_8U, cv::Scalar(0));
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      const auto k = static_cast<std::size_t>(r * img.cols + c);
      if (on_wall[k] > 0 && 2 * on_wall[k] >= in_front[k]) occupied.at<std::uint8_t>(r, c) = 255;
    }
  }
  // Gaps between scan lines are not holes in the wall.
  cv::morphologyEx(occupied, occupied, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));

  const std::vector<V3> none;
  const std::vector<V3>& occluders = pts.occluders != nullptr ? *pts.occluders : none;
  std::vector<std::uint8_t> clear(n, 0), looked(n, 0), shadow(n);
  const double min_elev = std::tan(kMinElevationDeg * M_PI / 180.0);
  for (const V3& st : stations) {
    const double ws = f.w(st);
    if (ws < kStationInFront) continue;
    std::fill(shadow.begin(), shadow.end(), 0);
    for (const V3& q : occluders) {
      const double wq = f.w(q);
      if (wq <= molding_max_depth || wq >= ws) continue;
      const double t = ws / (ws - wq);  // the ray station -> q meets the plane at st + t (q - st)
      const V3 hit = st + t * (q - st);
      const Eigen::Vector2d rel = hit.head<2>() - f.start;
      const double u = f.dir.dot(rel), v = hit.z() - f.floor_z;
      const double half = 0.5 * s.voxel * t;
      const int c0 = static_cast<int>(std::floor((u - half) / s.cell)), c1 = static_cast<int>(std::floor((u + half) / s.cell));
      const int r0 = static_cast<int>(std::floor((v - half) / s.cell)), r1 = static_cast<int>(std::floor((v + half) / s.cell));
      if (c1 < 0 || r1 < 0 || c0 >= img.cols || r0 >= img.rows) continue;
      for (int r = std::max(0, r0); r <= std::min(img.rows - 1, r1); ++r) {
        for (int c = std::max(0, c0); c <= std::min(img.cols - 1, c1); ++c) shadow[static_cast<std::size_t>(r * img.cols + c)] = 1;
      }
    }
    for (int r = 0; r < img.rows; ++r) {
      for (int c = 0; c < img.cols; ++c) {
        const V3 target = f.at((c + 0.5) * s.cell, (r + 0.5) * s.cell, 0.0);
        const V3 ray = target - st;
        if (ray.z() < min_elev * ray.head<2>().norm()) continue;  // below the scanner's field of view
        const auto k = static_cast<std::size_t>(r * img.cols + c);
        looked[k] = 1;
        if (!shadow[k]) clear[k] = 1;
      }
    }
  }
  img.labels.assign(n, WallImage::unseen);
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      const auto k = static_cast<std::size_t>(r * img.cols + c);
      if (occupied.at<std::uint8_t>(r, c)) img.labels[k] = WallImage::occupied;
      else if (clear[k]) img.labels[k] = WallImage::empty;
      else if (looked[k]) img.labels[k] = WallImage::occluded;
    }
  }
  // The floor's and the ceiling's bands hold the slabs' points, not the wall's: their cells
  // take the label of the first row inside (a door's hole goes down to the floor, a wall's
  // face too), so that no band of "empty" joins every opening along the wall.
  const int low = std::min(img.rows - 1, static_cast<int>(std::ceil(kSlabBand / s.cell)));
  const int high = std::max(0, img.rows - 1 - static_cast<int>(std::ceil(kSlabBand / s.cell)));
  if (low < high) {
    for (int c = 0; c < img.cols; ++c) {
      for (int r = 0; r < low; ++r) img.labels[static_cast<std::size_t>(r * img.cols + c)] = img.labels[static_cast<std::size_t>(low * img.cols + c)];
      for (int r = high + 1; r < img.rows; ++r) img.labels[static_cast<std::size_t>(r * img.cols + c)] = img.labels[static_cast<std::size_t>(high * img.cols + c)];
    }
  }
  return img;
}

// Empty regions of the image, their sides pushed through occluded cells (an opening goes on
// behind a curtain) until the wall itself bounds them.
std::vector<Candidate> empty_regions(const WallImage& img, const OpeningsConfig& config) {
  cv::Mat empty(img.rows, img.cols, CV_8U, cv::Scalar(0));
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      if (img.at(c, r) == WallImage::empty) empty.at<std::uint8_t>(r, c) = 255;
    }
  }
  cv::morphologyEx(empty, empty, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(empty, labels, stats, centroids, 4, CV_32S);
  std::vector<Candidate> out;
  const double cell = img.cell;
  for (int k = 1; k < count; ++k) {
    int c0 = stats.at<int>(k, cv::CC_STAT_LEFT), r0 = stats.at<int>(k, cv::CC_STAT_TOP);
    int c1 = c0 + stats.at<int>(k, cv::CC_STAT_WIDTH) - 1, r1 = r0 + stats.at<int>(k, cv::CC_STAT_HEIGHT) - 1;
    if ((c1 - c0 + 1) * cell < 0.5 * config.min_width || (r1 - r0 + 1) * cell < 0.5 * config.min_height) continue;
    const auto share = [&](int ca, int cb, int ra, int rb, WallImage::Label label) {
      int n = 0, hit = 0;
      for (int r = std::max(0, ra); r <= std::min(img.rows - 1, rb); ++r) {
        for (int c = std::max(0, ca); c <= std::min(img.cols - 1, cb); ++c) {
          ++n;
          hit += img.at(c, r) == label;
        }
      }
      return n ? static_cast<double>(hit) / n : 0.0;
    };
    // Grow a side while the line beyond it is mostly occluded (not wall).
    Candidate cand{};
    const auto grow = [&](int& edge, int step, bool vertical_line, bool& hidden) {
      int moved = 0;
      for (;;) {
        const int next = edge + step;
        if (next < 0 || next >= (vertical_line ? img.cols : img.rows)) break;
        const double occluded = vertical_line ? share(next, next, r0, r1, WallImage::occluded) : share(c0, c1, next, next, WallImage::occluded);
        const double empty_share = vertical_line ? share(next, next, r0, r1, WallImage::empty) : share(c0, c1, next, next, WallImage::empty);
        if (occluded + empty_share < 0.6 || occluded < 0.3) break;
        edge = next;
        ++moved;
      }
      hidden = moved > 2;
    };
    grow(c0, -1, true, cand.hidden_left);
    grow(c1, +1, true, cand.hidden_right);
    grow(r0, -1, false, cand.hidden_bottom);
    grow(r1, +1, false, cand.hidden_top);
    cand.u0 = c0 * cell;
    cand.u1 = (c1 + 1) * cell;
    cand.v0 = r0 * cell;
    cand.v1 = (r1 + 1) * cell;
    cand.empty_share = share(c0, c1, r0, r1, WallImage::empty);
    cand.occluded_share = share(c0, c1, r0, r1, WallImage::occluded);
    out.push_back(cand);
  }
  // Noise breaks one empty region into pieces whose rectangles overlap: one candidate.
  for (bool merged = true; merged;) {
    merged = false;
    for (std::size_t a = 0; a < out.size() && !merged; ++a) {
      for (std::size_t b = a + 1; b < out.size() && !merged; ++b) {
        Candidate& p = out[a];
        const Candidate& q = out[b];
        const double du = std::min(p.u1, q.u1) - std::max(p.u0, q.u0), dv = std::min(p.v1, q.v1) - std::max(p.v0, q.v0);
        if (du <= 0 || dv <= 0) continue;
        const double area_p = (p.u1 - p.u0) * (p.v1 - p.v0), area_q = (q.u1 - q.u0) * (q.v1 - q.v0);
        const double total = area_p + area_q;
        p.empty_share = (p.empty_share * area_p + q.empty_share * area_q) / total;
        p.occluded_share = (p.occluded_share * area_p + q.occluded_share * area_q) / total;
        p.hidden_left = (p.u0 <= q.u0 ? p.hidden_left : q.hidden_left);
        p.hidden_right = (p.u1 >= q.u1 ? p.hidden_right : q.hidden_right);
        p.hidden_bottom = (p.v0 <= q.v0 ? p.hidden_bottom : q.hidden_bottom);
        p.hidden_top = (p.v1 >= q.v1 ? p.hidden_top : q.hidden_top);
        p.u0 = std::min(p.u0, q.u0);
        p.u1 = std::max(p.u1, q.u1);
        p.v0 = std::min(p.v0, q.v0);
        p.v1 = std::max(p.v1, q.v1);
        out.erase(out.begin() + static_cast<std::ptrdiff_t>(b));
        merged = true;
      }
    }
  }
  return out;
}

enum class SideName { left, right, bottom, top };

struct SideFit {
  std::optional<double> edge;  // refined position (u for left/right, v for bottom/top)
  Opening::Side signature = Opening::Side::none;
  double molding_width = 0.0;  // of the plateau, when a molding
  double scatter = 0.0;        // of the slices' edge positions (1.4826 MAD)
};

// The reveal of a side: the median position of the points on the jamb surface behind the
// wall's face (an open leaf stands in front and leaves it alone). Its first centimetres first;
// where the leaf's own thickness shades them (the hinge side), the reveal further back, up to
// half the thickest wall, taken only when its points stand on one plane across the wall (a
// room seen behind the opening scatters along it).
std::optional<double> jamb_edge(const std::vector<Eigen::Vector3d>& near, const Candidate& c, SideName side, const Scales& s,
                                double max_thickness) {
  const double edge0 = side == SideName::left ? c.u0 : c.u1;
  const double margin = 0.5 * (1.0 - kSideMiddle) * (c.v1 - c.v0);
  const double search = 3.0 * s.cell + 0.05;
  const auto reveal_u = [&](double depth) {
    std::vector<double> u;
    for (const auto& p : near) {
      if (p.y() < c.v0 + margin || p.y() > c.v1 - margin || std::abs(p.x() - edge0) > search) continue;
      if (p.z() > -s.band - 0.005 || p.z() < -depth) continue;
      u.push_back(p.x());
    }
    return u;
  };
  const std::vector<double> first = reveal_u(std::min(kRevealDepth, 0.5 * max_thickness));
  if (first.size() >= kMinJambPoints) return median(first);
  const std::vector<double> deeper = reveal_u(0.5 * max_thickness);
  if (deeper.size() < kMinJambPoints) return std::nullopt;
  const double m = median(deeper);
  if (robust_scatter(deeper, m) > std::max(s.cell, 2.0 * s.sigma)) return std::nullopt;
  return m;
}

// One side of a candidate: its position from the last wall (or molding) points before the
// hole, slice by slice, and the depth profile across it: a plateau standing proud of the wall
// next to the edge is a molding (Fig. 9, f1 not constant), points going back into the wall
// at the edge are a recess's reveal (Fig. 10).
SideFit fit_side(const std::vector<Eigen::Vector3d>& near, const Candidate& c, SideName side, const Scales& s,
                 double molding_max_depth, double max_thickness) {
  const bool vertical = side == SideName::left || side == SideName::right;
  const double sign = (side == SideName::left || side == SideName::bottom) ? -1.0 : 1.0;  // outward
  const double edge0 = side == SideName::left ? c.u0 : side == SideName::right ? c.u1 : side == SideName::bottom ? c.v0 : c.v1;
  const double along0 = vertical ? c.v0 : c.u0, along1 = vertical ? c.v1 : c.u1;
  const double margin = 0.5 * (1.0 - kSideMiddle) * (along1 - along0);
  const double a0 = along0 + margin, a1 = along1 - margin;
  const double search = 3.0 * s.cell + 0.02;
  // Slices no thinner than the image cell: each should hold a scan line's points.
  const double slice = std::max(kSliceLength, s.cell);
  const int slices = std::max(1, static_cast<int>((a1 - a0) / slice));
  std::vector<double> last(static_cast<std::size_t>(slices), std::numeric_limits<double>::quiet_NaN());
  for (const auto& p : near) {
    const double across = vertical ? p.x() : p.y(), along = vertical ? p.y() : p.x();
    if (along < a0 || along >= a1) continue;
    if (p.z() < -s.band || p.z() > molding_max_depth) continue;
    const double out = sign * (across - edge0);  // > 0 outside the hole
    if (out < -search || out > search) continue;
    const auto k = static_cast<std::size_t>(std::min(slices - 1, static_cast<int>((along - a0) / slice)));
    // The wall point nearest the hole in this slice.
    if (std::isnan(last[k]) || out < sign * (last[k] - edge0)) last[k] = across;
  }
  std::vector<double> found;
  for (double x : last) {
    if (!std::isnan(x)) found.push_back(x);
  }
  SideFit fit;
  if (found.size() < std::max<std::size_t>(3, static_cast<std::size_t>(slices) / 3)) return fit;
  const double edge = median(found);
  fit.edge = edge;
  fit.scatter = robust_scatter(found, edge);
  // Depth profile outward from the edge.
  const double bin = std::max(kProfileBin, s.cell / 3.0);
  const int bins = static_cast<int>(kProfileReach / bin);
  std::vector<std::vector<double>> depth(static_cast<std::size_t>(bins));
  int reveal = 0;
  const double reveal_band = std::max(s.cell, 2.0 * s.sigma);
  // The reveal's first centimetres behind the face: a neighbour room's face further back is
  // parallel to the wall, not a reveal.
  const double reveal_depth = std::min(kRevealDepth, 0.5 * max_thickness);
  for (const auto& p : near) {
    const double across = vertical ? p.x() : p.y(), along = vertical ? p.y() : p.x();
    if (along < a0 || along >= a1) continue;
    const double out = sign * (across - edge);
    if (std::abs(out) <= reveal_band && p.z() < -s.band - 0.005 && p.z() > -reveal_depth) ++reveal;
    if (out < 0 || out >= kProfileReach || p.z() < -s.band || p.z() > molding_max_depth) continue;
    depth[std::min(static_cast<std::size_t>(bins - 1), static_cast<std::size_t>(out / bin))].push_back(p.z());
  }
  // f1 (Fig. 9): a plateau proud of the wall from the edge outward, then the wall. A bin's
  // median is proud when it stands 3 standard errors clear of the wall (1.25 sigma / sqrt(n)).
  int plateau_end = -1;
  bool wall_beyond = false;
  for (int b = 0; b < bins; ++b) {
    const auto& d = depth[static_cast<std::size_t>(b)];
    if (d.size() < 3) continue;
    const double m = median(d);
    const double proud = std::max(0.006, 3.0 * 1.25 * s.sigma / std::sqrt(static_cast<double>(d.size())));
    if (m >= proud) {
      if (wall_beyond) break;
      if (plateau_end == b - 1 || plateau_end >= 0 || b <= 1) plateau_end = b;
      else break;
    } else if (m < 0.5 * proud) {
      wall_beyond = plateau_end >= 0;
      if (wall_beyond || b > 1) break;
    }
  }
  const double plateau = (plateau_end + 1) * bin;
  if (plateau >= 0.02 && wall_beyond) {
    fit.signature = Opening::Side::molding;
    fit.molding_width = plateau;
  } else if (reveal >= kMinRevealPoints) {
    fit.signature = Opening::Side::recess;
  }
  return fit;
}

// A door leaf closed in the opening: points a little behind the face over most of it.
std::optional<double> closed_leaf(const std::vector<Eigen::Vector3d>& near, const Opening& o, const Scales& s,
                                  double max_thickness) {
  const double mu = 0.1 * o.width(), mv = 0.1 * o.height();
  const int cols = std::max(1, static_cast<int>(0.8 * o.width() / 0.05)), rows = std::max(1, static_cast<int>(0.8 * o.height() / 0.05));
  std::vector<std::uint8_t> hit(static_cast<std::size_t>(cols * rows), 0);
  std::vector<double> depths;
  for (const auto& p : near) {
    if (p.x() < o.u0 + mu || p.x() >= o.u1 - mu || p.y() < o.v0 + mv || p.y() >= o.v1 - mv) continue;
    if (p.z() >= -s.band || p.z() < -max_thickness) continue;
    const int c = std::min(cols - 1, static_cast<int>((p.x() - o.u0 - mu) / 0.05));
    const int r = std::min(rows - 1, static_cast<int>((p.y() - o.v0 - mv) / 0.05));
    hit[static_cast<std::size_t>(r * cols + c)] = 1;
    depths.push_back(-p.z());
  }
  const double covered = static_cast<double>(std::count(hit.begin(), hit.end(), 1)) / static_cast<double>(hit.size());
  if (covered < 0.5 || depths.size() < 20) return std::nullopt;
  std::sort(depths.begin(), depths.end());
  const double q1 = depths[depths.size() / 4], q3 = depths[3 * depths.size() / 4];
  if (q3 - q1 > std::max(0.01, 3.0 * s.sigma)) return std::nullopt;  // not one flat leaf
  return depths[depths.size() / 2];
}

// A leaf standing open into the room: points on a vertical plane through one of the hinges,
// reaching out over most of the opening's width. The hinge's side (a SideName), -1 for none.
int leaf_at(const std::vector<Eigen::Vector3d>& near, const Opening& o, double hinge, double toward, double sigma);

int leaf_hinge(const std::vector<Eigen::Vector3d>& near, const Opening& o, double sigma) {
  // The candidate's sides are a few cells off where a leaf stands: try hinges near each.
  for (int k = 0; k < 2 * kHingeSteps + 1; ++k) {
    for (const bool at_start : {true, false}) {
      const double shift = (k % 2 ? 1.0 : -1.0) * ((k + 1) / 2) * kHingeStep;
      const int side = leaf_at(near, o, (at_start ? o.u0 : o.u1) + shift, at_start ? 1.0 : -1.0, sigma);
      if (side >= 0) return static_cast<int>(at_start ? SideName::left : SideName::right);
    }
  }
  return -1;
}

// A leaf hinged at `hinge`, opening `toward` (+1: towards larger u): 0 when found, -1 not.
// A point is on the leaf within an angle of its line or, near the hinge, within the range
// noise across it (2.5 sigma: at 15 mm noise a point 0.2 m out lies 0.075 rad off).
int leaf_at(const std::vector<Eigen::Vector3d>& near, const Opening& o, double hinge, double toward, double sigma) {
  {
    std::vector<std::pair<double, double>> polar;  // (angle from the wall, distance from the hinge)
    for (const auto& p : near) {
      if (p.y() < o.v0 + 0.2 * o.height() || p.y() > o.v0 + 0.8 * o.height() || p.z() < kLeafMinDistance) continue;
      const double du = toward * (p.x() - hinge), r = std::hypot(du, p.z());
      if (r > o.width() * 1.05) continue;
      polar.emplace_back(std::atan2(p.z(), du), r);
    }
    if (polar.size() < 30) return -1;
    std::vector<double> angles;
    for (const auto& [a, r] : polar) angles.push_back(a);
    const double angle = median(angles);
    const int bins = 10;
    std::vector<int> filled(bins, 0);
    std::size_t on_line = 0;
    for (const auto& [a, r] : polar) {
      if (std::abs(a - angle) > kLeafAngleTolerance && r * std::abs(std::sin(a - angle)) > 2.5 * sigma) continue;
      ++on_line;
      filled[static_cast<std::size_t>(std::min(bins - 1, static_cast<int>(r / o.width() * bins)))] = 1;
    }
    if (static_cast<double>(on_line) >= 0.6 * static_cast<double>(polar.size()) && std::count(filled.begin(), filled.end(), 1) >= 6) return 0;
  }
  return -1;
}

// A step profile (position, depth) split into two constant levels, inside before `at` and
// outside after it, at the split of least squared error of those rising outward; at least
// `min_points` on each side.
struct StepSplit {
  double at = 0.0;
  double inside = 0.0, outside = 0.0;
};

std::optional<StepSplit> step_split(std::vector<std::pair<double, double>> profile, std::size_t min_points) {
  const std::size_t n = profile.size();
  if (n < 2 * min_points) return std::nullopt;
  std::sort(profile.begin(), profile.end());
  std::vector<double> sum(n + 1, 0.0), sum2(n + 1, 0.0);  // prefix sums of depth and its square
  for (std::size_t i = 0; i < n; ++i) {
    sum[i + 1] = sum[i] + profile[i].second;
    sum2[i + 1] = sum2[i] + profile[i].second * profile[i].second;
  }
  const auto sse = [&](std::size_t from, std::size_t to) {  // of [from, to) about its mean
    const double s1 = sum[to] - sum[from];
    return sum2[to] - sum2[from] - s1 * s1 / static_cast<double>(to - from);
  };
  std::optional<StepSplit> best;
  double best_sse = std::numeric_limits<double>::infinity();
  for (std::size_t k = min_points; k <= n - min_points; ++k) {
    if (profile[k].first == profile[k - 1].first) continue;
    const double e = sse(0, k) + sse(k, n);
    // Only a rise outward: a fall is something behind the face beyond the side (the corner
    // where the wall turns away: the sparse living room's D2, 0.5 m from it).
    const double inside = sum[k] / static_cast<double>(k), outside = (sum[n] - sum[k]) / static_cast<double>(n - k);
    if (e < best_sse && outside > inside) {
      best_sse = e;
      best = StepSplit{0.5 * (profile[k - 1].first + profile[k].first), inside, outside};
    }
  }
  return best;
}

// Closed doors whose leaf the wall's band cannot tell from the wall (noise as large as the
// leaf's offset): the leaf is a surface set back from the face, reaching the floor. Cells
// whose median depth lies clearly behind the face (3 standard errors of the median), grown
// into rectangles; each side is where the profile across it steps up from the leaf to the
// wall or its molding (half the step; Fig. 10).
std::vector<Opening> recessed_leaves(const std::vector<Eigen::Vector3d>& near, const WallImage& img, const Wall& wall, const WallFrame& f,
                                     const Scales& s, const OpeningsConfig& config) {
  constexpr double kMaxLeafSetBack = 0.10;
  constexpr double kStepReach = 0.5;  // how far beyond a set-back region's side its leaf may end
  constexpr std::size_t kMinStepPoints = 10;
  const double cell = std::max(s.cell, 0.05);
  const int cols = std::max(1, static_cast<int>(std::ceil(f.width / cell))), rows = std::max(1, static_cast<int>(std::ceil(f.height / cell)));
  std::vector<std::vector<double>> depth(static_cast<std::size_t>(cols * rows));
  for (const auto& p : near) {
    if (p.z() < -kMaxLeafSetBack || p.z() > config.molding_max_depth || p.y() < kSlabBand) continue;
    const int c = static_cast<int>(std::floor(p.x() / cell)), r = static_cast<int>(std::floor(p.y() / cell));
    if (c >= 0 && r >= 0 && c < cols && r < rows) depth[static_cast<std::size_t>(r * cols + c)].push_back(p.z());
  }
  // A cell's test pools the cells around it until 3 standard errors of the median (1.25 sigma
  // / sqrt(n)) come down to the 1 cm set-back it must resolve: at 15 mm noise and 1 degree
  // steps a 7 cm cell holds 2-4 points, and the 2 cm leaf of a closed door stayed within its
  // own cells' noise. Where the cells hold enough (the default profile) nothing is pooled.
  constexpr double kResolvedSetBack = 0.01;
  const std::size_t wanted = static_cast<std::size_t>(std::ceil(std::pow(3.0 * 1.25 * s.sigma / kResolvedSetBack, 2)));
  std::vector<std::size_t> filled;
  for (const auto& d : depth) {
    if (!d.empty()) filled.push_back(d.size());
  }
  int pool = 0;  // cells on each side
  if (!filled.empty()) {
    std::nth_element(filled.begin(), filled.begin() + static_cast<std::ptrdiff_t>(filled.size() / 2), filled.end());
    const double typical = static_cast<double>(filled[filled.size() / 2]);
    while (pool < 3 && std::pow(2 * pool + 1, 2) * typical < static_cast<double>(wanted)) ++pool;
  }
  cv::Mat behind(rows, cols, CV_8U, cv::Scalar(0));
  std::vector<double> pooled;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      if (depth[static_cast<std::size_t>(r * cols + c)].empty()) continue;
      pooled.clear();
      for (int rr = std::max(0, r - pool); rr <= std::min(rows - 1, r + pool); ++rr) {
        for (int cc = std::max(0, c - pool); cc <= std::min(cols - 1, c + pool); ++cc) {
          const auto& d = depth[static_cast<std::size_t>(rr * cols + cc)];
          pooled.insert(pooled.end(), d.begin(), d.end());
        }
      }
      if (pooled.size() < 3) continue;
      const double limit = std::max(kResolvedSetBack, 3.0 * 1.25 * s.sigma / std::sqrt(static_cast<double>(pooled.size())));
      if (median(pooled) < -limit) behind.at<std::uint8_t>(r, c) = 255;
    }
  }
  if (pool > 0) spdlog::debug("openings: {} set-back cells pooled {} around ({} points wanted)", wall.id, pool, wanted);
  cv::morphologyEx(behind, behind, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  cv::morphologyEx(behind, behind, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(behind, labels, stats, centroids, 4, CV_32S);
  std::vector<Opening> out;
  for (int k = 1; k < count; ++k) {
    const int c0 = stats.at<int>(k, cv::CC_STAT_LEFT), r0 = stats.at<int>(k, cv::CC_STAT_TOP);
    const int c1 = c0 + stats.at<int>(k, cv::CC_STAT_WIDTH), r1 = r0 + stats.at<int>(k, cv::CC_STAT_HEIGHT);
    Opening o;
    o.wall = wall.id;
    o.faces = {wall.id};
    o.u0 = c0 * cell;
    o.u1 = c1 * cell;
    o.v0 = r0 * cell;
    o.v1 = r1 * cell;
    spdlog::debug("openings: {} set-back region u {:.3f}..{:.3f} v {:.3f}..{:.3f}", wall.id, o.u0, o.u1, o.v0, o.v1);
    if (o.v0 > config.door_sill_max + cell) {
      // Its foot hidden (a sofa in front) or lost in the floor's noisy band: it reaches the
      // floor unless the wall's own face shows below it over nearly all of its width (a recess
      // that stops above the floor has wall under all of it).
      int wall_like = 0, total = 0;
      const double floor_band = 3.0 * s.sigma + cell;
      for (int r = std::max(0, static_cast<int>(floor_band / cell)); r < r0; ++r) {
        for (int c = c0; c < c1; ++c) {
          ++total;
          const auto& d = depth[static_cast<std::size_t>(r * cols + c)];
          const int ic = std::min(img.cols - 1, static_cast<int>((c + 0.5) * cell / img.cell));
          const int ir = std::min(img.rows - 1, static_cast<int>((r + 0.5) * cell / img.cell));
          if (d.size() >= 3 && img.at(ic, ir) == WallImage::occupied &&
              median(d) > -std::max(0.01, 3.0 * 1.25 * s.sigma / std::sqrt(static_cast<double>(d.size())))) {
            ++wall_like;
          }
        }
      }
      if (total > 0 && wall_like >= kWallBelowShare * total) continue;
      o.bottom = Opening::Side::none;
    }
    if (o.width() < std::max(config.min_width, 0.5) || o.v1 < 1.5) continue;
    if (o.v1 >= f.height - cell) continue;  // a set-back band up to the ceiling is the wall's own shape
    // The leaf's set-back: the median over its inner part.
    std::vector<double> inner;
    for (const auto& p : near) {
      if (p.x() > o.u0 + 0.2 * o.width() && p.x() < o.u1 - 0.2 * o.width() && p.y() > 0.2 * o.v1 && p.y() < 0.8 * o.v1 &&
          p.z() > -kMaxLeafSetBack && p.z() < config.molding_max_depth) {
        inner.push_back(p.z());
      }
    }
    if (inner.size() < 20) continue;
    const double leaf = median(inner);
    // Each side: where the profile across it steps up from the leaf to the wall or its
    // molding. The set-back cells can stop short of the leaf's edge when the step is about the
    // noise, so the profile runs from the region's middle to half a metre beyond its side, and
    // the step is the two-level split of least squares over all its points (Fig. 10's step
    // profile, located by every point of the side rather than by one bin's median).
    const auto step = [&](bool vertical, double edge0, double sign) -> std::optional<double> {
      const double a0 = vertical ? o.v1 * 0.2 : o.u0 + 0.2 * o.width(), a1 = vertical ? o.v1 * 0.8 : o.u1 - 0.2 * o.width();
      const double middle = vertical ? 0.5 * (o.u0 + o.u1) : 0.5 * (o.v0 + o.v1);
      const double limit = vertical ? f.width : f.height;
      const double outer = std::clamp(edge0 + sign * kStepReach, 0.0, limit);
      std::vector<std::pair<double, double>> profile;  // (outward from the middle, depth)
      for (const auto& p : near) {
        const double across = vertical ? p.x() : p.y(), along = vertical ? p.y() : p.x();
        if (along < a0 || along > a1 || p.z() < -kMaxLeafSetBack || p.z() > config.molding_max_depth) continue;
        const double outward = sign * (across - middle);
        if (outward >= 0.0 && outward <= sign * (outer - middle)) profile.emplace_back(outward, p.z());
      }
      const auto split = step_split(profile, kMinStepPoints);
      if (!split || split->outside - split->inside < std::max(0.5 * std::abs(leaf), 2.0 * s.sigma / std::sqrt(static_cast<double>(kMinStepPoints)))) {
        if (split) {
          spdlog::debug("openings: {} no step {} at {:.3f} m: {:.4f} inside, {:.4f} outside, {} points", wall.id, vertical ? (sign < 0 ? "left" : "right") : "top",
                        middle + sign * split->at, split->inside, split->outside, profile.size());
        }
        return std::nullopt;
      }
      return middle + sign * split->at;
    };
    const auto left = step(true, o.u0, -1.0), right = step(true, o.u1, 1.0), top = step(false, o.v1, 1.0);
    spdlog::debug("openings: {} set-back {:.3f} m, steps {} {} {}", wall.id, leaf, left.has_value(), right.has_value(), top.has_value());
    if (!left || !right || !top) continue;
    o.u0 = *left;
    o.u1 = *right;
    o.v1 = *top;
    o.v0 = 0.0;
    o.left = o.right = o.top = Opening::Side::recess;
    o.type = Opening::Type::door;
    o.state = Opening::State::closed;
    o.leaf_depth = -leaf;
    o.empty_share = 0.0;
    out.push_back(o);
  }
  return out;
}

std::string fmt_m(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", x);
  return buf;
}

struct WallResult {
  WallImage image;
  std::vector<Opening> openings;
  std::vector<std::string> notes;
};

WallResult openings_of_wall(const BuildingModel& model, std::size_t wall_index, const WallPoints& pts,
                            const std::vector<V3>& stations, const Scales& s, const OpeningsConfig& config) {
  WallResult out;
  const Wall& wall = model.walls[wall_index];
  const WallFrame f = frame_of(model, wall);
  out.image = label_wall(wall, f, pts, stations, s, config.molding_max_depth);
  const bool seen = std::any_of(stations.begin(), stations.end(), [&](const V3& st) { return f.w(st) >= kStationInFront; });
  if (!wall.observed) {
    out.notes.push_back("wall " + wall.id + ": an unobserved boundary (no surface backs it; the data ends there); no openings looked for");
    return out;
  }
  if (pts.near.empty()) {
    out.notes.push_back("wall " + wall.id + ": no points near its plane; no openings looked for");
    return out;
  }
  if (!seen) {
    out.notes.push_back("wall " + wall.id + ": no station stands in front of it, so an empty region cannot be told from an occluded one; no openings looked for");
    return out;
  }
  for (const Candidate& c : empty_regions(out.image, config)) {
    Opening o;
    o.wall = wall.id;
    o.faces = {wall.id};
    o.u0 = c.u0;
    o.u1 = c.u1;
    o.v0 = c.v0;
    o.v1 = c.v1;
    o.empty_share = c.empty_share;
    o.occluded_share = c.occluded_share;
    const std::string where = "wall " + wall.id + ": empty region u " + fmt_m(c.u0) + ".." + fmt_m(c.u1) + " m, v " + fmt_m(c.v0) + ".." + fmt_m(c.v1) + " m";
    // The floor's own noisy band can cover the foot of a door: an unframed bottom side within
    // that band of the floor (3 cells and 3 sigma) is the floor, not a sill.
    const bool near_floor = c.v0 <= std::max(config.door_sill_max, 3.0 * s.cell + 3.0 * s.sigma);
    bool reaches_floor = c.v0 <= config.door_sill_max || (near_floor && c.hidden_bottom);
    if (!reaches_floor && near_floor) {
      reaches_floor = fit_side(pts.near, c, SideName::bottom, s, config.molding_max_depth, config.max_wall_thickness).signature == Opening::Side::none;
    }
    // An open leaf stands on its hinge at one side: that side's wall points are the leaf's,
    // so the jamb behind the face gives the edge there.
    const int hinge = reaches_floor ? leaf_hinge(pts.near, o, s.sigma) : -1;  // a SideName, or -1
    int framed = 0;
    std::vector<double> molding_widths;
    std::vector<std::pair<SideName, double>> hidden_sides;  // and the width of its molding seen past the occluder
    std::vector<double> scatters;
    for (SideName side : {SideName::left, SideName::right, SideName::bottom, SideName::top}) {
      const bool hidden = side == SideName::left ? c.hidden_left : side == SideName::right ? c.hidden_right : side == SideName::bottom ? c.hidden_bottom : c.hidden_top;
      if (side == SideName::bottom && reaches_floor) continue;
      double& edge = side == SideName::left ? o.u0 : side == SideName::right ? o.u1 : side == SideName::bottom ? o.v0 : o.v1;
      if (hidden && hinge != static_cast<int>(side)) {  // an open leaf shades its hinge side: its jamb shows the edge
        // Where the wall shows again: its last points before the hidden part, slice by slice
        // (finer than the image's cells), and how much of the molding shows there.
        const SideFit wall_end = fit_side(pts.near, c, side, s, config.molding_max_depth, config.max_wall_thickness);
        if (wall_end.edge) edge = *wall_end.edge;
        hidden_sides.push_back({side, wall_end.signature == Opening::Side::molding ? wall_end.molding_width : 0.0});
        continue;
      }
      SideFit fit = fit_side(pts.near, c, side, s, config.molding_max_depth, config.max_wall_thickness);
      if (hinge == static_cast<int>(side)) {
        fit.edge = jamb_edge(pts.near, c, side, s, config.max_wall_thickness);
        fit.signature = fit.edge ? Opening::Side::recess : Opening::Side::none;
      }
      if (fit.edge) edge = *fit.edge;
      (side == SideName::left ? o.left : side == SideName::right ? o.right : side == SideName::bottom ? o.bottom : o.top) = fit.signature;
      framed += fit.signature != Opening::Side::none;
      if (fit.signature == Opening::Side::molding) molding_widths.push_back(fit.molding_width);
      if (fit.edge) scatters.push_back(fit.scatter);
    }
    o.edge_scatter = median(scatters);
    // A side hidden behind something ends where the wall shows again; its molding, as wide as
    // the visible sides' (one frame), begins there: the opening is one molding width in from
    // the molding's outer edge, of which the part seen past the occluder is already counted.
    if (!molding_widths.empty()) {
      const double mw = median(molding_widths);
      for (const auto& [side, molding_seen] : hidden_sides) {
        double& edge = side == SideName::left ? o.u0 : side == SideName::right ? o.u1 : side == SideName::bottom ? o.v0 : o.v1;
        const double hidden_part = std::max(0.0, mw - molding_seen);
        edge += (side == SideName::left || side == SideName::bottom) ? hidden_part : -hidden_part;
      }
    }
    spdlog::debug("openings: {} candidate u {:.3f}..{:.3f} v {:.3f}..{:.3f} -> u {:.3f}..{:.3f} v {:.3f}..{:.3f}, sides {} {} {} {}, hinge {}",
                  wall.id, c.u0, c.u1, c.v0, c.v1, o.u0, o.u1, o.v0, o.v1, to_string(o.left), to_string(o.right), to_string(o.bottom),
                  to_string(o.top), hinge);
    if (reaches_floor) o.v0 = 0.0;
    if (o.width() < config.min_width || o.height() < config.min_height) {
      out.notes.push_back(where + ": " + fmt_m(o.width()) + " x " + fmt_m(o.height()) + " m, smaller than an opening; not one");
      continue;
    }
    if (framed < 2) {
      out.notes.push_back(where + ": " + std::to_string(framed) +
                          " of its sides framed by a molding or a reveal; taken for a gap in the scan, not an opening");
      continue;
    }
    if (o.v1 >= f.height - s.cell || (o.u0 <= s.cell && o.u1 >= f.width - s.cell)) {
      out.notes.push_back(where + ": would cut the wall in two (it reaches the ceiling or both corners); not modelled as an opening");
      continue;
    }
    o.molding = (o.left == Opening::Side::molding) + (o.right == Opening::Side::molding) + (o.top == Opening::Side::molding) +
                    (o.bottom == Opening::Side::molding) >= 2;
    if (reaches_floor) {
      if (const auto leaf = closed_leaf(pts.near, o, s, config.max_wall_thickness)) {
        o.type = Opening::Type::door;
        o.state = Opening::State::closed;
        o.leaf_depth = *leaf;
      } else if (hinge >= 0) {
        o.type = Opening::Type::door;
        o.state = Opening::State::open;
      } else {
        o.type = Opening::Type::passage;
      }
    } else {
      o.type = Opening::Type::window;
    }
    out.openings.push_back(o);
  }
  for (Opening& o : recessed_leaves(pts.near, out.image, wall, f, s, config)) {
    const bool known = std::any_of(out.openings.begin(), out.openings.end(), [&](const Opening& k) {
      return o.u0 < k.u1 && k.u0 < o.u1 && o.v0 < k.v1 && k.v0 < o.v1;
    });
    if (known) continue;  // the empty region showed it already
    // The sides' signatures: a molding beside the step.
    Candidate c{o.u0, o.u1, o.v0, o.v1};
    for (SideName side : {SideName::left, SideName::right, SideName::top}) {
      const SideFit fit = fit_side(pts.near, c, side, s, config.molding_max_depth, config.max_wall_thickness);
      if (fit.signature == Opening::Side::molding) (side == SideName::left ? o.left : side == SideName::right ? o.right : o.top) = fit.signature;
    }
    o.molding = (o.left == Opening::Side::molding) + (o.right == Opening::Side::molding) + (o.top == Opening::Side::molding) >= 2;
    out.openings.push_back(o);
  }
  // Overlapping candidates of one wall: the larger stands.
  std::sort(out.openings.begin(), out.openings.end(), [](const Opening& a, const Opening& b) { return a.width() * a.height() > b.width() * b.height(); });
  std::vector<Opening> kept;
  for (const Opening& o : out.openings) {
    const bool overlaps = std::any_of(kept.begin(), kept.end(), [&](const Opening& k) {
      return o.u0 < k.u1 && k.u0 < o.u1 && o.v0 < k.v1 && k.v0 < o.v1;
    });
    if (overlaps) {
      out.notes.push_back("wall " + wall.id + ": opening candidate at u " + fmt_m(o.u0) + " m overlaps a larger one; dropped");
      continue;
    }
    kept.push_back(o);
  }
  std::sort(kept.begin(), kept.end(), [](const Opening& a, const Opening& b) { return a.u0 < b.u0; });
  out.openings = std::move(kept);
  return out;
}

int framed_sides(const Opening& o) {
  return (o.left != Opening::Side::none) + (o.right != Opening::Side::none) + (o.top != Opening::Side::none) + (o.bottom != Opening::Side::none);
}

}  // namespace

double wall_floor_z(const BuildingModel& model, const Wall& wall) { return frame_of(model, wall).floor_z; }

double opening_cell_size(const BuildingModel& model) { return std::clamp(1.5 * model.point_spacing_p90, 0.01, 0.08); }

void cut_openings_into_breps(BuildingModel& model) {
  for (Room& room : model.rooms) {
    std::vector<BRepOpening> cuts;
    for (const Opening& o : model.openings) {
      const Wall* first = nullptr;
      for (const Wall& w : model.walls) {
        if (w.id == o.wall) first = &w;
      }
      if (first == nullptr) continue;
      const WallFrame f0 = frame_of(model, *first);
      for (std::size_t slot = 0; slot < room.walls.size(); ++slot) {
        const Wall& w = model.walls[static_cast<std::size_t>(room.walls[slot])];
        if (std::find(o.faces.begin(), o.faces.end(), w.id) == o.faces.end()) continue;
        const WallFrame f = frame_of(model, w);
        BRepOpening cut;
        cut.wall_slot = slot;
        cut.element = o.id;
        // The rectangle in this face's coordinates (the far face of a wall runs the other way).
        const V3 a = f0.at(o.u0, o.v0, 0.0), b = f0.at(o.u1, o.v1, 0.0);
        const double ua = f.dir.dot(a.head<2>() - f.start), ub = f.dir.dot(b.head<2>() - f.start);
        cut.u0 = std::min(ua, ub);
        cut.u1 = std::max(ua, ub);
        cut.v0 = o.type == Opening::Type::window ? a.z() - f.floor_z : 0.0;
        cut.v1 = b.z() - f.floor_z;
        cut.reaches_floor = o.type != Opening::Type::window;
        cut.depth = kSingleSidedPocket;
        for (const VolumetricWall& v : model.volumetric_walls) {
          if (v.face_a == w.id || v.face_b == w.id) cut.depth = v.thickness;
        }
        const double margin = 0.01;
        if (cut.u0 < margin || cut.u1 > f.width - margin || cut.v1 > f.height - margin || (!cut.reaches_floor && cut.v0 < margin)) {
          model.notes.push_back("opening " + o.id + ": reaches the edge of face " + w.id + "; not cut into room " + room.id + "'s B-Rep");
          continue;
        }
        cuts.push_back(cut);
      }
    }
    std::vector<Column> columns;
    for (const int c : room.columns) columns.push_back(model.columns[static_cast<std::size_t>(c)]);
    auto plain = build_room_brep(room, model.walls, columns);
    if (!plain) continue;  // the structure stage built it, so this does not happen
    room.brep = std::move(plain).value();
    if (cuts.empty()) continue;
    auto brep = build_room_brep(room, model.walls, columns, cuts);
    if (!brep) {
      model.notes.push_back("room " + room.id + ": openings not cut into its B-Rep: " + brep.error().message);
      continue;
    }
    const TopologyReport t = check_topology(*brep, static_cast<int>(columns.size()));
    if (!t.ok()) {
      model.notes.push_back("room " + room.id + ": openings not cut into its B-Rep, which would fail the topology check (" +
                            (t.problems.empty() ? "Euler-Poincare " + std::to_string(t.euler_poincare) : t.problems.front()) + ")");
      continue;
    }
    room.brep = std::move(brep).value();
  }
}

Eigen::Vector3d opening_center(const BuildingModel& model, const Opening& o) {
  for (const Wall& w : model.walls) {
    if (w.id == o.wall) return frame_of(model, w).at(0.5 * (o.u0 + o.u1), 0.5 * (o.v0 + o.v1), 0.0);
  }
  return Eigen::Vector3d::Zero();
}

OpeningsResult find_openings(const PointCloud& cloud, const std::vector<Eigen::Vector3d>& stations, BuildingModel& model,
                             const OpeningsConfig& config) {
  const auto t0 = std::chrono::steady_clock::now();
  OpeningsResult result;
  Scales s;
  s.sigma = std::max(0.001, model.noise_sigma);
  s.cell = config.cell_size > 0 ? config.cell_size : opening_cell_size(model);
  s.band = std::max(0.01, 3.0 * s.sigma);
  s.voxel = std::max(0.03, 2.0 * s.cell);
  const Buckets buckets(cloud, 0.5);
  // Occluders per room, shared by its walls.
  std::vector<std::vector<V3>> occluders(model.rooms.size());
  parallel_for_each_index(model.rooms.size(), config.threads, [&](std::size_t r) {
    occluders[r] = room_occluders(cloud, buckets, model.rooms[r], s.voxel);
  });
  std::vector<WallResult> per_wall(model.walls.size());
  parallel_for_each_index(model.walls.size(), config.threads, [&](std::size_t i) {
    const Wall& wall = model.walls[i];
    const WallFrame f = frame_of(model, wall);
    WallPoints pts;
    const double reach = config.max_wall_thickness + 0.1, front = kNearFront;
    Eigen::Vector2d lo = wall.start.cwiseMin(wall.end) - Eigen::Vector2d::Constant(std::max(reach, front) + 0.2);
    Eigen::Vector2d hi = wall.start.cwiseMax(wall.end) + Eigen::Vector2d::Constant(std::max(reach, front) + 0.2);
    buckets.visit(lo, hi, [&](std::uint32_t k) {
      const Eigen::Vector3f& p = cloud.points[k];
      const double u = f.u(p), v = f.v(p), w = f.w(p);
      if (u < -0.2 || u > f.width + 0.2 || v < -0.05 || v > f.height + 0.05 || w < -reach || w > front) return;
      pts.near.emplace_back(u, v, w);
    });
    std::vector<V3> room_stations;
    std::size_t room_index = 0;
    for (std::size_t r = 0; r < model.rooms.size(); ++r) {
      if (model.rooms[r].id != wall.room) continue;
      room_index = r;
      for (const int st : model.rooms[r].stations) {
        if (st >= 0 && static_cast<std::size_t>(st) < stations.size()) room_stations.push_back(stations[static_cast<std::size_t>(st)]);
      }
    }
    pts.occluders = occluders.empty() ? nullptr : &occluders[room_index];
    per_wall[i] = openings_of_wall(model, i, pts, room_stations, s, config);
  });

  // One opening seen from both sides of a wall is one opening: the side that framed more of
  // it stands, and lists both faces.
  std::vector<Opening> all;
  for (auto& w : per_wall) {
    for (auto& o : w.openings) all.push_back(o);
    for (auto& n : w.notes) model.notes.push_back(n);
    result.images.push_back(std::move(w.image));
  }
  std::vector<bool> merged(all.size(), false);
  const auto wall_of = [&](const std::string& id) -> const Wall& {
    for (const Wall& w : model.walls) {
      if (w.id == id) return w;
    }
    return model.walls.front();
  };
  for (std::size_t a = 0; a < all.size(); ++a) {
    if (merged[a]) continue;
    for (std::size_t b = a + 1; b < all.size(); ++b) {
      if (merged[b] || all[a].wall == all[b].wall) continue;
      const Wall& wa = wall_of(all[a].wall);
      const Wall& wb = wall_of(all[b].wall);
      if (wa.plane.head<2>().dot(wb.plane.head<2>()) > -0.95) continue;
      const V3 ca = opening_center(model, all[a]), cb = opening_center(model, all[b]);
      const V3 n(wa.plane.x(), wa.plane.y(), 0.0);
      const V3 gap = cb - ca;
      const double across = std::abs(gap.dot(n.normalized()));
      const double along = (gap - gap.dot(n.normalized()) * n.normalized()).norm();
      if (across > config.max_wall_thickness || along > 0.5 * std::min(all[a].width(), all[b].width())) continue;
      Opening& keep = framed_sides(all[b]) > framed_sides(all[a]) ? all[b] : all[a];
      Opening& drop = &keep == &all[a] ? all[b] : all[a];
      keep.faces = {keep.wall, drop.wall};
      if (drop.type == Opening::Type::door && keep.type == Opening::Type::passage) {
        keep.type = Opening::Type::door;  // the leaf stands on the other side
        keep.state = drop.state;
        keep.leaf_depth = drop.leaf_depth;
      }
      merged[&drop == &all[a] ? a : b] = true;
      if (merged[a]) break;
    }
  }
  int next_id = 1;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (merged[i]) continue;
    Opening o = all[i];
    o.id = "o" + std::to_string(next_id++);
    const Wall& w = wall_of(o.wall);
    o.rooms = {w.room};
    if (o.type != Opening::Type::window) {
      if (o.faces.size() > 1) {
        o.rooms.push_back(wall_of(o.faces[1]).room);
      } else {
        // The room behind: along the wall's outward normal from the opening's centre.
        const V3 c = opening_center(model, o);
        for (double behind = 0.1; behind <= config.max_wall_thickness + 0.3 && o.rooms.size() < 2; behind += 0.05) {
          const Eigen::Vector2d p = c.head<2>() - behind * w.plane.head<2>().normalized();
          for (const Room& r : model.rooms) {
            if (r.id != w.room && inside_outline(r.outline, p)) {
              o.rooms.push_back(r.id);
              break;
            }
          }
        }
      }
      if (o.rooms.size() == 2) {
        const std::pair<std::string, std::string> link = std::minmax(o.rooms[0], o.rooms[1]);
        if (std::find(model.room_links.begin(), model.room_links.end(), link) == model.room_links.end()) model.room_links.push_back(link);
      }
    }
    model.openings.push_back(std::move(o));
  }
  cut_openings_into_breps(model);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::debug("openings: {} found on {} walls in {:.2f} s (cell {:.3f} m, band {:.3f} m)", model.openings.size(), model.walls.size(),
                result.seconds, s.cell, s.band);
  return result;
}

}  // namespace tlsbim::proc

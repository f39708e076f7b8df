#include "room_cloud.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

namespace tlsbim::furn::detail {

RoomCloud room_cloud(const PointCloud& cloud, const proc::BuildingModel& model, const proc::Room& room, const std::vector<V3>& stations) {
  RoomCloud rc;
  rc.id = room.id;
  rc.floor = room.floor_plane;
  for (const int w : room.walls) {
    if (model.walls[static_cast<std::size_t>(w)].observed) rc.walls.push_back(model.walls[static_cast<std::size_t>(w)].plane);
  }
  for (const int s : room.stations) {
    if (s >= 0 && static_cast<std::size_t>(s) < stations.size()) rc.stations.push_back(stations[static_cast<std::size_t>(s)]);
  }
  for (const int wi : room.walls) {
    const proc::Wall& w = model.walls[static_cast<std::size_t>(wi)];
    rc.wall_bands.push_back({w.plane, w.start, w.end});
  }
  V2 lo(1e30, 1e30), hi(-1e30, -1e30);
  for (const auto& p : room.outline) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (const auto& pf : cloud.points) {
    const V3 p = pf.cast<double>();
    if (p.x() < lo.x() || p.y() < lo.y() || p.x() > hi.x() || p.y() > hi.y()) continue;
    const double up = p.z() - proc::z_on(room.floor_plane, p.head<2>());
    const double down = proc::z_on(room.ceiling_plane, p.head<2>()) - p.z();
    if (down < 0.03) continue;
    if (!proc::inside_outline(room.outline, p.head<2>())) continue;
    // The floor's margin, and near a wall: close to its plane within its extent (a room's
    // outline need not be convex, so a wall's plane may cross the room elsewhere).
    if (rc.left_out(p)) continue;
    // A column is structure, not furniture (a round basket has a column's cross-section).
    bool on_column = false;
    for (const int ci : room.columns) {
      const proc::Column& col = model.columns[static_cast<std::size_t>(ci)];
      const V2 d = p.head<2>() - col.center;
      if (col.shape == proc::Column::Shape::circle) {
        on_column = on_column || d.norm() < col.radius + kWallMargin;
      } else {
        const V2 local = Eigen::Rotation2Dd(-col.yaw) * d;
        on_column = on_column || (std::abs(local.x()) < 0.5 * col.size.x() + kWallMargin && std::abs(local.y()) < 0.5 * col.size.y() + kWallMargin);
      }
    }
    if (on_column) continue;
    rc.points.push_back(p);
    rc.up.push_back(up);
  }
  rc.alive.assign(rc.points.size(), 1);
  return rc;
}

// A region's principal frame from its points: the scatter's axes, the extents along them
// (2nd..98th percentile) and their centre.
void measure(const RoomCloud& rc, Region& r) {
  V2 mean = V2::Zero();
  for (const auto i : r.points) mean += rc.points[i].head<2>();
  mean /= static_cast<double>(r.points.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const auto i : r.points) {
    const V2 d = rc.points[i].head<2>() - mean;
    scatter += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
  r.major = eig.eigenvectors().col(1).normalized();
  const V2 minor(-r.major.y(), r.major.x());
  std::vector<double> a, b;
  for (const auto i : r.points) {
    const V2 d = rc.points[i].head<2>() - mean;
    a.push_back(d.dot(r.major));
    b.push_back(d.dot(minor));
  }
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  const auto q = [](const std::vector<double>& v, double f) { return v[static_cast<std::size_t>(f * static_cast<double>(v.size() - 1))]; };
  r.length = q(a, 0.98) - q(a, 0.02);
  r.width = q(b, 0.98) - q(b, 0.02);
  r.centre = mean + 0.5 * (q(a, 0.98) + q(a, 0.02)) * r.major + 0.5 * (q(b, 0.98) + q(b, 0.02)) * minor;
}

// Compact regions of the alive points whose height lies in [z0, z1]: a binary image at
// `pixel`, closed over `close` pixels, 8-connected.
std::vector<Region> slice_regions(const RoomCloud& rc, double z0, double z1, double pixel, int close, const std::vector<char>* exclude) {
  std::vector<std::size_t> idx;
  V2 lo(1e30, 1e30), hi(-1e30, -1e30);
  for (std::size_t i = 0; i < rc.points.size(); ++i) {
    if (!rc.alive[i] || rc.up[i] < z0 || rc.up[i] > z1 || (exclude != nullptr && (*exclude)[i])) continue;
    idx.push_back(i);
    lo = lo.cwiseMin(rc.points[i].head<2>());
    hi = hi.cwiseMax(rc.points[i].head<2>());
  }
  std::vector<Region> out;
  if (idx.size() < 10) return out;
  lo -= V2::Constant(2 * pixel);
  const int cols = static_cast<int>((hi.x() - lo.x()) / pixel) + 3, rows = static_cast<int>((hi.y() - lo.y()) / pixel) + 3;
  cv::Mat mask(rows, cols, CV_8U, cv::Scalar(0));
  const auto cell = [&](const V3& p) { return cv::Point(static_cast<int>((p.x() - lo.x()) / pixel), static_cast<int>((p.y() - lo.y()) / pixel)); };
  for (const std::size_t i : idx) mask.at<std::uint8_t>(cell(rc.points[i])) = 255;
  if (close > 0) cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * close + 1, 2 * close + 1)));
  cv::Mat labels;
  const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
  std::vector<Region> regions(static_cast<std::size_t>(n));
  for (const std::size_t i : idx) {
    const int l = labels.at<int>(cell(rc.points[i]));
    if (l > 0) regions[static_cast<std::size_t>(l)].points.push_back(i);
  }
  for (auto& r : regions) {
    if (r.points.size() < 10) continue;
    measure(rc, r);
    out.push_back(std::move(r));
  }
  return out;
}

// The region without its pixels of a single point: a vertical face stacks the slice's scan
// lines in one pixel, while mixed pixels and range noise past an edge scatter one by one
// (the square basket beside the living room's sofa on the rough profile: 0.40 x 0.33 m with
// them, 0.27 x 0.26 m without). Empty when too little is left.
std::optional<Region> stacked_part(const RoomCloud& rc, const Region& r, double pixel) {
  std::unordered_map<std::int64_t, int> count;
  const auto key = [&](std::size_t i) {
    return static_cast<std::int64_t>(std::floor(rc.points[i].x() / pixel)) * 1000003 + static_cast<std::int64_t>(std::floor(rc.points[i].y() / pixel));
  };
  for (const auto i : r.points) ++count[key(i)];
  Region out;
  for (const auto i : r.points) {
    if (count[key(i)] >= 2) out.points.push_back(i);
  }
  if (out.points.size() < 10 || out.points.size() == r.points.size()) return std::nullopt;
  measure(rc, out);
  return out;
}

// The region measured along `dir` instead of its scatter axis: extents (2nd..98th percentile)
// and their centre, the longer side as its major axis.
Region along(const RoomCloud& rc, const Region& r, V2 dir) {
  Region out = r;
  dir.normalize();
  const V2 normal(-dir.y(), dir.x());
  std::vector<double> a, b;
  for (const auto i : r.points) {
    a.push_back(rc.points[i].head<2>().dot(dir));
    b.push_back(rc.points[i].head<2>().dot(normal));
  }
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  const auto q = [](const std::vector<double>& v, double f) { return v[static_cast<std::size_t>(f * static_cast<double>(v.size() - 1))]; };
  const double la = q(a, 0.98) - q(a, 0.02), lb = q(b, 0.98) - q(b, 0.02);
  out.centre = 0.5 * (q(a, 0.98) + q(a, 0.02)) * dir + 0.5 * (q(b, 0.98) + q(b, 0.02)) * normal;
  out.major = la >= lb ? dir : normal;
  out.length = std::max(la, lb);
  out.width = std::min(la, lb);
  return out;
}

}  // namespace tlsbim::furn::detail

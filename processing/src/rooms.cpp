// Room segmentation from above (station-based clustering, seed 003 sec. 4.3 in spirit). The
// ceiling slab says where there is a room; the tops of the walls, the points just below the
// ceiling (above every door and window head), say where one room ends: at ceiling height
// neighbouring rooms are separated by their wall. A room is what a scan station reaches in
// the closed ceiling without crossing a wall top; a region no station stands in is reported,
// not modelled.
//
// Sparse scans sample the ceiling near the walls in rings tens of centimetres apart, so the
// ceiling is closed over the gaps its spacing leaves (StructureScale::ceiling_gap_m) and the
// wall tops, dilated over theirs (wall_top_gap_m), keep that closing from joining rooms.
#include <opencv2/imgproc.hpp>

#include <map>

#include "structure_internal.hpp"

namespace tlsbim::proc::detail {
namespace {

// Fills the holes of a binary region (columns, unseen ceiling patches).
cv::Mat fill_holes(const cv::Mat& region) {
  cv::Mat padded;
  cv::copyMakeBorder(region, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  cv::Mat outside = padded.clone();
  cv::floodFill(outside, cv::Point(0, 0), 128);
  cv::Mat filled = padded.clone();
  filled.setTo(255, outside == 0);
  return filled(cv::Rect(1, 1, region.cols, region.rows)).clone();
}

cv::Mat disc(double radius_m, double pixel) {
  const int r = std::max(1, static_cast<int>(std::lround(radius_m / pixel)));
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
}

// Below the wall-top band, the depth of wall taken to enclose the ceiling's holes (see
// segment_rooms): down to about door-head height under a 3 m ceiling.
constexpr double kUpperWallBand = 0.6;

}  // namespace

std::vector<RoomRegion> segment_rooms(const PointCloud& cloud, const Grid& grid, const Slabs& slabs,
                                      const std::vector<Eigen::Vector3d>& stations, const StructureConfig& config,
                                      const StructureScale& scale, std::vector<std::string>& notes) {
  cv::Mat ceiling = cv::Mat::zeros(grid.rows, grid.cols, CV_8U);
  cv::Mat top_count = cv::Mat::zeros(grid.rows, grid.cols, CV_16U);
  cv::Mat upper_wall = cv::Mat::zeros(grid.rows, grid.cols, CV_8U);
  const double half = 0.5 * slabs.epsilon;
  // The wall tops start clear of the ceiling slab's own noise (its tail beyond 4 sigma).
  const double top_from = std::max(half, 4.0 * scale.noise_m) + 0.01;
  const double top_to = std::max(top_from + 0.05, config.wall_top_band_m);
  for (const auto& p : cloud.points) {
    const double below = height_above(slabs.ceiling_plane, p);  // the ceiling's normal points down: below the ceiling is positive
    int c = 0, r = 0;
    if (!grid.to_pixel(p.x(), p.y(), c, r)) continue;
    if (std::abs(below) < half) {
      ceiling.at<std::uint8_t>(r, c) = 255;
    } else if (below > top_from && below < top_to) {
      auto& n = top_count.at<std::uint16_t>(r, c);
      if (n < 65535) ++n;
    } else if (below >= top_to && below < top_to + kUpperWallBand) {
      upper_wall.at<std::uint8_t>(r, c) = 255;
    }
  }
  const cv::Mat wall_top = top_count >= 1;
  cv::Mat closed;
  cv::bitwise_or(ceiling, wall_top, closed);
  cv::morphologyEx(closed, closed, cv::MORPH_CLOSE, disc(scale.ceiling_gap_m, grid.pixel));
  // A sparse scan leaves holes in its ceiling wider than any closing bridges (far from the
  // stations, at grazing incidence); enclosed by ceiling and wall tops, they are ceiling. Far
  // walls are sampled as sparsely as that ceiling: a hole in a corner reaches the outside
  // between the points of their tops unless, for the fill, the walls are taken over a deeper
  // band below the ceiling (above doors and most furniture) and closed over twice the
  // ceiling's gap. What that fill adds stops that far short of the walls, and is grown back
  // to where the rest of the ceiling meets the tops' barrier (wall_top_gap_m from them), no
  // further: through a gap in the tops it reaches less than a wall's thickness beyond.
  closed = fill_holes(closed);
  const double tops_gap = 2.0 * scale.ceiling_gap_m;
  cv::Mat enclosing, tops_closed;
  cv::bitwise_or(upper_wall, wall_top, enclosing);
  cv::dilate(enclosing, tops_closed, disc(tops_gap, grid.pixel));
  cv::bitwise_or(closed, tops_closed, tops_closed);
  cv::Mat enclosed = fill_holes(tops_closed) & ~tops_closed;
  cv::dilate(enclosed, enclosed, disc(std::max(tops_gap - scale.wall_top_gap_m, grid.pixel), grid.pixel));
  closed.setTo(255, enclosed);
  cv::Mat barrier;
  cv::dilate(wall_top, barrier, disc(scale.wall_top_gap_m, grid.pixel));
  cv::Mat allowed = closed.clone();
  allowed.setTo(0, barrier);
  cv::Mat labels;
  const int count = cv::connectedComponents(allowed, labels, 4, CV_32S);

  std::map<int, std::vector<int>> stations_of_label;
  for (std::size_t s = 0; s < stations.size(); ++s) {
    int c = 0, r = 0;
    if (!grid.to_pixel(stations[s].x(), stations[s].y(), c, r)) {
      notes.push_back("station " + std::to_string(s) + " lies outside the scanned area");
      continue;
    }
    // The nearest open ceiling pixel within 0.5 m of the station.
    int best = 0;
    double best_d = 1e300;
    const int reach = static_cast<int>(0.5 / grid.pixel);
    for (int dr = -reach; dr <= reach; ++dr) {
      for (int dc = -reach; dc <= reach; ++dc) {
        const int rr = r + dr, cc = c + dc;
        if (rr < 0 || cc < 0 || rr >= grid.rows || cc >= grid.cols) continue;
        const int l = labels.at<int>(rr, cc);
        const double d = dr * dr + dc * dc;
        if (l > 0 && d < best_d) {
          best_d = d;
          best = l;
        }
      }
    }
    if (best == 0) {
      notes.push_back("station " + std::to_string(s) + " has no ceiling above it within 0.5 m");
      continue;
    }
    stations_of_label[best].push_back(static_cast<int>(s));
  }

  std::vector<double> area_of(static_cast<std::size_t>(count), 0.0);
  for (int r = 0; r < labels.rows; ++r) {
    for (int c = 0; c < labels.cols; ++c) area_of[static_cast<std::size_t>(labels.at<int>(r, c))] += grid.pixel * grid.pixel;
  }
  // A room grows back over the barrier it was cut by (up to the wall face), and on over the
  // ceiling closed only over the gaps of dense sampling, so that what stands in front of a wall
  // at the top (a curtain box) does not cut the room short; every pixel goes to the room that
  // reaches it first, so rooms never overlap.
  cv::Mat fine;
  cv::bitwise_or(ceiling, wall_top, fine);
  cv::morphologyEx(fine, fine, cv::MORPH_CLOSE, disc(0.04, grid.pixel));
  cv::Mat domain;
  cv::dilate(allowed, domain, disc(scale.wall_top_gap_m + grid.pixel, grid.pixel));
  cv::bitwise_and(domain, closed, domain);
  cv::bitwise_or(domain, fine, domain);
  std::vector<int> room_of_label(static_cast<std::size_t>(count), -1);
  std::vector<RoomRegion> rooms;
  for (int l = 1; l < count; ++l) {
    const auto it = stations_of_label.find(l);
    const double area = area_of[static_cast<std::size_t>(l)];
    if (it == stations_of_label.end()) {
      if (area >= config.min_room_area) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "a ceiling region of %.1f m^2 holds no scan station (seen through an opening?); not modelled as a room", area);
        notes.emplace_back(buf);
      }
      continue;
    }
    if (area < config.min_room_area) {
      notes.push_back("the ceiling region above station " + std::to_string(it->second.front()) + " is only " +
                      std::to_string(area).substr(0, 4) + " m^2; not modelled as a room");
      continue;
    }
    room_of_label[static_cast<std::size_t>(l)] = static_cast<int>(rooms.size());
    RoomRegion room;
    room.stations = it->second;
    rooms.push_back(std::move(room));
  }
  // Multi-source breadth-first growth over the domain, from every room's own pixels.
  cv::Mat owner(grid.rows, grid.cols, CV_32S, cv::Scalar(-1));
  std::vector<cv::Point> frontier;
  for (int r = 0; r < labels.rows; ++r) {
    for (int c = 0; c < labels.cols; ++c) {
      const int room = room_of_label[static_cast<std::size_t>(labels.at<int>(r, c))];
      if (room >= 0) {
        owner.at<int>(r, c) = room;
        frontier.emplace_back(c, r);
      }
    }
  }
  while (!frontier.empty()) {
    std::vector<cv::Point> next;
    for (const cv::Point& q : frontier) {
      const int room = owner.at<int>(q.y, q.x);
      for (const cv::Point d : {cv::Point(1, 0), cv::Point(-1, 0), cv::Point(0, 1), cv::Point(0, -1)}) {
        const cv::Point n = q + d;
        if (n.x < 0 || n.y < 0 || n.x >= grid.cols || n.y >= grid.rows) continue;
        if (owner.at<int>(n.y, n.x) >= 0 || domain.at<std::uint8_t>(n.y, n.x) == 0) continue;
        owner.at<int>(n.y, n.x) = room;
        next.push_back(n);
      }
    }
    frontier = std::move(next);
  }
  for (std::size_t k = 0; k < rooms.size(); ++k) {
    // Pixel-sized dents along the boundary (unsampled pixels at the face) closed.
    cv::Mat own = owner == static_cast<int>(k);
    cv::morphologyEx(own, own, cv::MORPH_CLOSE, disc(2.0 * grid.pixel, grid.pixel));
    rooms[k].mask = fill_holes(own);
    rooms[k].area = static_cast<double>(cv::countNonZero(rooms[k].mask)) * grid.pixel * grid.pixel;
  }
  return rooms;
}

}  // namespace tlsbim::proc::detail

// Room segmentation by the ceiling slab seen from above, seeded by the scan stations
// (station-based clustering, seed 003 sec. 4.3 in spirit): at ceiling height neighbouring
// rooms are separated by the full thickness of their wall (door heads stop below the
// ceiling), so the ceiling slab falls into one connected region per room. Stations that
// stand in the same region are one room; a region without a station is reported, not modelled.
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

}  // namespace

std::vector<RoomRegion> segment_rooms(const PointCloud& cloud, const Grid& grid, const Slabs& slabs,
                                      const std::vector<Eigen::Vector3d>& stations, const StructureConfig& config,
                                      std::vector<std::string>& notes) {
  cv::Mat ceiling = cv::Mat::zeros(grid.rows, grid.cols, CV_8U);
  const double half = 0.5 * slabs.epsilon;
  for (const auto& p : cloud.points) {
    if (std::abs(height_above(slabs.ceiling_plane, p)) >= half) continue;
    int c = 0, r = 0;
    if (grid.to_pixel(p.x(), p.y(), c, r)) ceiling.at<std::uint8_t>(r, c) = 255;
  }
  // Close the gaps between scan lines far from the stations (a few cm), never a wall's thickness.
  const int radius = std::max(1, static_cast<int>(std::lround(0.04 / grid.pixel)));
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
  cv::morphologyEx(ceiling, ceiling, cv::MORPH_CLOSE, kernel);
  // Stray slab points inside a wall (mixed pixels at the lintel of a door) can bridge two
  // rooms by a thin neck: label the regions after an erosion that breaks necks thinner than
  // a wall, then grow the labels back over the closed slab.
  const int neck = std::max(1, static_cast<int>(std::lround(0.05 / grid.pixel)));
  cv::Mat core;
  cv::erode(ceiling, core, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * neck + 1, 2 * neck + 1)));
  cv::Mat labels;
  const int count = cv::connectedComponents(core, labels, 8, CV_32S);
  for (int step = 0; step < neck + 1; ++step) {
    cv::Mat grown = labels.clone();
    for (int r = 0; r < labels.rows; ++r) {
      for (int c = 0; c < labels.cols; ++c) {
        if (labels.at<int>(r, c) != 0 || ceiling.at<std::uint8_t>(r, c) == 0) continue;
        for (int dr = -1; dr <= 1 && grown.at<int>(r, c) == 0; ++dr) {
          for (int dc = -1; dc <= 1; ++dc) {
            const int rr = r + dr, cc = c + dc;
            if (rr < 0 || cc < 0 || rr >= labels.rows || cc >= labels.cols) continue;
            if (labels.at<int>(rr, cc) > 0) {
              grown.at<int>(r, c) = labels.at<int>(rr, cc);
              break;
            }
          }
        }
      }
    }
    labels = grown;
  }

  std::map<int, std::vector<int>> stations_of_label;
  for (std::size_t s = 0; s < stations.size(); ++s) {
    int c = 0, r = 0;
    if (!grid.to_pixel(stations[s].x(), stations[s].y(), c, r)) {
      notes.push_back("station " + std::to_string(s) + " lies outside the scanned area");
      continue;
    }
    // The nearest ceiling pixel within 0.5 m above the station.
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

  std::vector<RoomRegion> rooms;
  std::vector<double> area_of(static_cast<std::size_t>(count), 0.0);
  for (int r = 0; r < labels.rows; ++r) {
    for (int c = 0; c < labels.cols; ++c) area_of[static_cast<std::size_t>(labels.at<int>(r, c))] += grid.pixel * grid.pixel;
  }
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
    RoomRegion room;
    room.mask = fill_holes(labels == l);
    room.stations = it->second;
    room.area = static_cast<double>(cv::countNonZero(room.mask)) * grid.pixel * grid.pixel;
    rooms.push_back(std::move(room));
  }
  return rooms;
}

}  // namespace tlsbim::proc::detail

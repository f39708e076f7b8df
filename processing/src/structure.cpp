// extract_structure: the steps of the paper's "Modeling of room structure" in order, each
// removing what it explains (floor/ceiling slabs, walls) before the next looks (columns).
#include "tlsbim/processing/structure.hpp"

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <string>

#include "columns.hpp"
#include "structure_internal.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/parallel.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/common/surface_statistics.hpp"
#include "tlsbim/processing/brep.hpp"
#include "wall_fit.hpp"

namespace tlsbim::proc {

double din18202_tolerance(FlatnessClass c, double measuring_distance) {
  // DIN 18202:2013 Table 3, limit values [mm] at measuring-point distances 0.1, 1, 4, 10, 15 m.
  static constexpr std::array<double, 5> kDistance{0.1, 1.0, 4.0, 10.0, 15.0};
  static constexpr std::array<double, 5> kLine5{5, 10, 15, 25, 30};
  static constexpr std::array<double, 5> kLine6{3, 5, 10, 20, 25};
  static constexpr std::array<double, 5> kLine7{2, 3, 8, 15, 20};
  const auto& row = c == FlatnessClass::line5 ? kLine5 : (c == FlatnessClass::line6 ? kLine6 : kLine7);
  const double d = std::clamp(measuring_distance, kDistance.front(), kDistance.back());
  std::size_t i = 0;
  while (i + 2 < kDistance.size() && d > kDistance[i + 1]) ++i;
  const double t = (d - kDistance[i]) / (kDistance[i + 1] - kDistance[i]);
  return 0.001 * (row[i] + t * (row[i + 1] - row[i]));
}

std::string StructureScale::summary() const {
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "noise %.1f mm, spacing %.1f mm (sparse end %.1f mm): pixel %.1f cm, ceiling gaps %.1f cm, wall-top gaps %.1f cm, "
                "wall cells %.1f x %.1f cm, bands %.0f/%.0f cm, column fit %.1f cm",
                1e3 * noise_m, 1e3 * spacing_m, 1e3 * spacing_p90_m, 100 * pixel_m, 100 * ceiling_gap_m, 100 * wall_top_gap_m,
                100 * wall_cell_m, 100 * wall_cell_depth_m, 100 * wall_band_inside_m, 100 * wall_band_outside_m, 100 * column_max_fit_rms_m);
  return buf;
}

StructureScale structure_scale(const PointCloud& cloud, const StructureConfig& config) {
  StructureScale s;
  s.pixel_m = config.pixel_size;
  s.wall_band_inside_m = config.wall_band_inside;
  s.wall_band_outside_m = config.wall_band_outside;
  s.column_max_fit_rms_m = config.column_max_fit_rms;
  if (!config.adapt_to_data) return s;
  SurfaceStatisticsConfig sc;
  sc.max_points = 600000;
  sc.threads = config.threads;
  const SurfaceStatistics m = measure_surfaces(cloud.points, std::nullopt, sc);
  if (!m.measured()) return s;
  s.noise_m = m.noise_m;
  s.spacing_m = m.spacing_m;
  s.spacing_p90_m = m.spacing_p90_m;
  const double sparse = m.spacing_p90_m, sigma = m.noise_m;
  s.pixel_m = std::clamp(0.4 * sparse, config.pixel_size, 0.05);
  s.ceiling_gap_m = std::clamp(3.0 * sparse, 0.04, 0.25);
  s.wall_top_gap_m = std::clamp(2.0 * sparse, 0.02, 0.15);
  s.wall_cell_m = std::clamp(std::max({0.05, 3.0 * sparse, 12.0 * sigma}), 0.05, 0.30);
  s.wall_cell_depth_m = std::max(0.03, 4.0 * sigma);
  s.wall_band_inside_m = std::max(config.wall_band_inside, 6.0 * sigma);
  s.wall_band_outside_m = std::max(config.wall_band_outside, 4.0 * sigma);
  s.column_max_fit_rms_m = std::max(config.column_max_fit_rms, 2.5 * sigma);
  s.slab_clearance_m = std::max(0.03, 3.0 * sigma);
  return s;
}

namespace {

using detail::Grid;
using detail::RoomRegion;
using detail::Slabs;
using detail::WallCandidate;
using detail::WallFit;

// The floor-plan line of a (near-vertical) wall plane at height z: a x + b y + c = 0.
Eigen::Vector3d line_at(const Eigen::Vector4d& plane, double z) { return {plane.x(), plane.y(), plane.z() * z + plane.w()}; }

double deg(double d) { return d * M_PI / 180.0; }

// Where two floor-plan lines cross; false when they meet flatter than `min_angle_deg`.
bool intersect(const Eigen::Vector3d& l1, const Eigen::Vector3d& l2, double min_angle_deg, Eigen::Vector2d& p) {
  const double det = l1.x() * l2.y() - l1.y() * l2.x();
  if (std::abs(det) < std::sin(deg(min_angle_deg))) return false;
  p = {(l1.y() * l2.z() - l2.y() * l1.z()) / det, (l2.x() * l1.z() - l1.x() * l2.z()) / det};
  return true;
}

Grid grid_over_ceiling(const PointCloud& cloud, const Slabs& slabs, double pixel, double margin) {
  std::vector<float> xs, ys;
  const std::size_t stride = std::max<std::size_t>(1, cloud.size() / 4'000'000);
  for (std::size_t i = 0; i < cloud.size(); i += stride) {
    const auto& p = cloud.points[i];
    if (std::abs(detail::height_above(slabs.ceiling_plane, p)) < 0.5 * slabs.epsilon) {
      xs.push_back(p.x());
      ys.push_back(p.y());
    }
  }
  // The extent without the farthest 0.1 % (stray returns through windows).
  const auto quantile = [](std::vector<float>& v, double q) {
    const auto k = static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return static_cast<double>(v[static_cast<std::size_t>(k)]);
  };
  Grid g;
  g.pixel = pixel;
  const double x0 = quantile(xs, 0.001) - margin, x1 = quantile(xs, 0.999) + margin;
  const double y0 = quantile(ys, 0.001) - margin, y1 = quantile(ys, 0.999) + margin;
  g.origin = {x0, y0};
  g.cols = static_cast<int>(std::ceil((x1 - x0) / pixel));
  g.rows = static_cast<int>(std::ceil((y1 - y0) / pixel));
  return g;
}

std::string fmt(const char* format, double a, double b = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b);
  return buf;
}

struct RoomWork {
  RoomRegion region;
  Slabs slabs;
  std::vector<WallCandidate> candidates;
  std::vector<int> wall_index;  // global index of each candidate's band
  std::vector<std::size_t> slice;
};

// What the steps hand on to each other.
struct Work {
  const PointCloud& cloud;
  const std::vector<Eigen::Vector3d>& stations;
  StructureConfig config;
  StructureScale scale;
  BuildingModel& model;
  Slabs global;
  Grid grid;
  std::vector<RoomWork> rooms;
  cv::Mat room_label, column_zone;  // CV_16U: room index + 1
  std::vector<const WallCandidate*> all_candidates;
  cv::Mat band_label;  // CV_32S: candidate index + 1
  std::vector<std::vector<std::size_t>> bands;

  int room_of(const Eigen::Vector3f& p) const {
    int c = 0, r = 0;
    return grid.to_pixel(p.x(), p.y(), c, r) ? static_cast<int>(room_label.at<std::uint16_t>(r, c)) - 1 : -1;
  }
};

Status check_input(const PointCloud& cloud, const std::vector<Eigen::Vector3d>& stations) {
  if (cloud.empty()) return make_error(Errc::invalid_data, "structure: the point cloud is empty");
  if (!is_consistent(cloud)) return make_error(Errc::invalid_data, "structure: the point cloud's arrays have different lengths");
  std::size_t non_finite = 0;
  for (const auto& p : cloud.points) non_finite += p.allFinite() ? 0u : 1u;
  if (non_finite > 0) {
    return make_error(Errc::invalid_data, "structure: " + std::to_string(non_finite) + " of " + std::to_string(cloud.size()) +
                                              " points are NaN or infinite; remove them before modelling");
  }
  if (cloud.size() < 1000) {
    return make_error(Errc::invalid_data, "structure: only " + std::to_string(cloud.size()) + " points, too few to model a room");
  }
  if (stations.empty()) return make_error(Errc::invalid_argument, "structure: no scan stations given; rooms are seeded by the stations");
  return {};
}

// 0. The sizes that follow from what the cloud measures (noise, spacing).
StructureConfig adapted(const StructureConfig& given, const StructureScale& scale) {
  StructureConfig config = given;
  config.pixel_size = scale.pixel_m;
  config.wall_band_inside = scale.wall_band_inside_m;
  config.wall_band_outside = scale.wall_band_outside_m;
  config.column_max_fit_rms = scale.column_max_fit_rms_m;
  return config;
}

// 1. Floor and ceiling of the whole cloud, and the voxel size.
Status find_storey_slabs(Work& w) {
  auto global = detail::find_slabs(w.cloud, {}, w.config.voxel_size, nullptr, w.stations, w.config.self_return_radius_m, w.scale.noise_m,
                                   &w.model.notes, w.config.threads);
  if (!global) return make_error(Errc::invalid_data, "structure: " + global.error().message);
  w.global = *global;
  w.model.voxel_size = global->epsilon;
  w.model.noise_sigma = global->sigma;
  spdlog::debug("structure: floor z = {:.3f} m ({} points), ceiling z = {:.3f} m ({} points), noise {:.1f} mm, epsilon {:.1f} cm",
                global->floor_z, global->floor_points, global->ceiling_z, global->ceiling_points, 1e3 * global->sigma,
                100.0 * global->epsilon);
  return {};
}

// 2. Rooms from the ceiling slab's top view, and the label images of rooms and column zones.
Status find_rooms(Work& w) {
  w.grid = grid_over_ceiling(w.cloud, w.global, w.config.pixel_size, w.config.top_view_margin_m);
  const Grid& grid = w.grid;
  if (static_cast<double>(grid.cols) * grid.rows > w.config.max_top_view_cells) {
    return make_error(Errc::invalid_data, fmt("structure: the ceiling spans %.0f x %.0f m, too large for one storey", grid.cols * grid.pixel,
                                              grid.rows * grid.pixel));
  }
  std::vector<RoomRegion> regions = detail::segment_rooms(w.cloud, grid, w.global, w.stations, w.config, w.scale, w.model.notes);
  if (regions.empty()) return make_error(Errc::invalid_data, "structure: no room found: no ceiling region holds a scan station");
  std::sort(regions.begin(), regions.end(), [](const auto& a, const auto& b) { return a.stations.front() < b.stations.front(); });
  w.rooms.resize(regions.size());
  w.room_label = cv::Mat::zeros(grid.rows, grid.cols, CV_16U);
  w.column_zone = cv::Mat::zeros(grid.rows, grid.cols, CV_16U);
  const int erode_px = static_cast<int>(std::lround(w.config.column_zone_inset_m / grid.pixel));
  const cv::Mat erode_kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * erode_px + 1, 2 * erode_px + 1));
  for (std::size_t r = 0; r < regions.size(); ++r) {
    w.rooms[r].region = std::move(regions[r]);
    w.room_label.setTo(static_cast<int>(r + 1), w.rooms[r].region.mask);
    cv::Mat inner;
    cv::erode(w.rooms[r].region.mask, inner, erode_kernel);
    w.column_zone.setTo(static_cast<int>(r + 1), inner);
  }
  return {};
}

// 3. Floor and ceiling per room (a strided subset is plenty for two planes).
void fit_room_slabs(Work& w) {
  const std::size_t n = w.rooms.size();
  std::vector<std::size_t> counts(n, 0);
  for (const auto& p : w.cloud.points) {
    const int r = w.room_of(p);
    if (r >= 0) ++counts[static_cast<std::size_t>(r)];
  }
  std::vector<std::vector<std::size_t>> subsets(n);
  std::vector<std::size_t> seen(n, 0);
  for (std::size_t i = 0; i < w.cloud.size(); ++i) {
    const int r = w.room_of(w.cloud.points[i]);
    if (r < 0) continue;
    const auto ri = static_cast<std::size_t>(r);
    const std::size_t stride = std::max<std::size_t>(1, counts[ri] / w.config.slab_fit_max_points);
    if (seen[ri]++ % stride == 0) subsets[ri].push_back(i);
  }
  std::vector<Result<Slabs>> found(n, Result<Slabs>(make_error(Errc::invalid_data, "not searched")));
  parallel_for_each_index(n, w.config.threads, [&](std::size_t r) {
    found[r] = detail::find_slabs(w.cloud, subsets[r], w.global.epsilon, &w.global, {}, 0.0, w.scale.noise_m);
  });
  for (std::size_t r = 0; r < n; ++r) {
    if (found[r]) {
      w.rooms[r].slabs = found[r].value();
    } else {
      w.rooms[r].slabs = w.global;
      w.model.notes.push_back("room-" + std::to_string(r + 1) + ": " + found[r].error().message + "; using the storey's floor and ceiling");
    }
  }
}

// 4a. Wall hypotheses from each room's top-view boundary.
void find_wall_candidates(Work& w) {
  for (std::size_t r = 0; r < w.rooms.size(); ++r) {
    RoomWork& room = w.rooms[r];
    room.candidates = detail::hough_wall_candidates(room.region, w.grid, w.config);
    for (const auto& c : room.candidates) {
      spdlog::debug("room-{} wall line: ({:.3f}, {:.3f}) dir ({:.3f}, {:.3f}) u {:.2f}..{:.2f}", r + 1, c.point.x(), c.point.y(),
                    c.direction.x(), c.direction.y(), c.u0, c.u1);
    }
    if (room.candidates.size() < 3) {
      w.model.notes.push_back("room-" + std::to_string(r + 1) + ": its boundary yields only " + std::to_string(room.candidates.size()) +
                              " wall lines; no walls modelled");
      room.candidates.clear();
    }
  }
  for (RoomWork& room : w.rooms) {
    for (const auto& c : room.candidates) {
      room.wall_index.push_back(static_cast<int>(w.all_candidates.size()));
      w.all_candidates.push_back(&c);
    }
  }
}

// 4b. A label image of the candidates' point bands: each pixel to the nearest line's band.
void label_wall_bands(Work& w) {
  const Grid& grid = w.grid;
  const StructureConfig& config = w.config;
  w.band_label = cv::Mat(grid.rows, grid.cols, CV_32S, cv::Scalar(0));
  cv::Mat band_distance(grid.rows, grid.cols, CV_32F, cv::Scalar(1e9));
  for (std::size_t g = 0; g < w.all_candidates.size(); ++g) {
    const WallCandidate& c = *w.all_candidates[g];
    const double u0 = c.u0 - config.wall_band_extension_m, u1 = c.u1 + config.wall_band_extension_m;
    Eigen::AlignedBox2d box;
    for (const double u : {u0, u1}) {
      for (const double t : {-config.wall_band_outside, config.wall_band_inside}) box.extend(c.point + u * c.direction + t * c.inward);
    }
    int c0 = 0, r0 = 0, c1 = 0, r1 = 0;
    grid.to_pixel(box.min().x(), box.min().y(), c0, r0);
    grid.to_pixel(box.max().x(), box.max().y(), c1, r1);
    for (int r = std::max(0, r0); r <= std::min(grid.rows - 1, r1); ++r) {
      for (int col = std::max(0, c0); col <= std::min(grid.cols - 1, c1); ++col) {
        const Eigen::Vector2d q = grid.centre(col, r) - c.point;
        const double u = q.dot(c.direction), t = q.dot(c.inward);
        if (u < u0 || u > u1 || t < -config.wall_band_outside || t > config.wall_band_inside) continue;
        const auto d = static_cast<float>(std::abs(t));
        if (d < band_distance.at<float>(r, col)) {
          band_distance.at<float>(r, col) = d;
          w.band_label.at<int>(r, col) = static_cast<int>(g + 1);
        }
      }
    }
  }
}

// 5. One pass: each point to its wall band, or to its room's top slice (column search).
void assign_points(Work& w) {
  w.bands.assign(w.all_candidates.size(), {});
  for (std::size_t i = 0; i < w.cloud.size(); ++i) {
    const auto& p = w.cloud.points[i];
    int c = 0, r = 0;
    if (!w.grid.to_pixel(p.x(), p.y(), c, r)) continue;
    const int g = w.band_label.at<int>(r, c) - 1;
    if (g >= 0) {
      w.bands[static_cast<std::size_t>(g)].push_back(i);
      continue;
    }
    const int room = static_cast<int>(w.column_zone.at<std::uint16_t>(r, c)) - 1;
    if (room < 0) continue;
    RoomWork& rw = w.rooms[static_cast<std::size_t>(room)];
    const double below_ceiling = detail::height_above(rw.slabs.ceiling_plane, p);
    if (below_ceiling > w.config.column_slice_top_m && below_ceiling < w.config.column_slice_bottom_m) rw.slice.push_back(i);
  }
}

// A plane (normal into `room`) on which another room's wall line lies, facing the other way,
// where that line passes `at` (a plane fitted on a short stretch runs askew over a long one):
// the far face of a wall between rooms.
bool is_face_of_another_room(const Work& w, const RoomWork& room, const Eigen::Vector4d& plane, const Eigen::Vector2d& at) {
  const Eigen::Vector2d n = plane.head<2>().normalized();
  const double tolerance = std::max(w.config.collinear_offset_pixels * w.grid.pixel, w.config.collinear_offset_sigmas * w.scale.noise_m);
  for (const RoomWork& other : w.rooms) {
    if (&other == &room) continue;
    for (const WallCandidate& c : other.candidates) {
      if (c.inward.normalized().dot(n) > -std::cos(deg(w.config.collinear_angle_deg))) continue;
      const Eigen::Vector2d d = c.direction.normalized();
      const double along = d.dot(at - c.point);
      if (along < c.u0 - w.config.max_wall_thickness || along > c.u1 + w.config.max_wall_thickness) continue;  // not beside `at`
      const Eigen::Vector2d q = c.point + std::clamp(along, c.u0, c.u1) * d;
      if (std::abs(n.dot(q) + plane.w() / plane.head<2>().norm()) > tolerance) continue;
      spdlog::debug("structure: a plane through ({:.2f}, {:.2f}) holds another room's wall line at ({:.2f}, {:.2f})", at.x(), at.y(), q.x(), q.y());
      return true;
    }
  }
  return false;
}

// 6a'. A line whose band holds no wall surface at all may lie short of its wall: far from the
// stations the ceiling is sampled in rings farther apart than its closing bridges, so the top
// view stops short of the wall (rooms.cpp; at 1 deg steps a ceiling 6 m from the nearest
// station is sampled in rings 0.45 m apart). Such a line is fitted again on bands reaching one
// ceiling gap further out at a time (the nearest surface first), up to
// StructureConfig::wall_search_beyond_m, without the points of another room's region (the far
// face of a shared wall), and never onto another room's wall face: the sparse school's
// corridor north face, 30 m from its nearest stations, holds fewer points than classroom 5's
// face 0.15 m behind it, whose points lie outside both rooms' regions.
void refit_beyond_the_top_view(const Work& w, std::vector<std::vector<WallFit>>& room_fits) {
  struct Retry {
    std::size_t room, line;
    std::vector<std::size_t> band;
  };
  std::vector<Retry> retries;
  for (std::size_t r = 0; r < w.rooms.size(); ++r) {
    for (std::size_t k = 0; k < room_fits[r].size(); ++k) {
      if (!room_fits[r][k].ok && room_fits[r][k].inliers == 0) retries.push_back({r, k, {}});
    }
  }
  if (retries.empty()) return;
  const double gap = std::max(w.scale.ceiling_gap_m, w.grid.pixel);
  const int stages = std::max(3, static_cast<int>(std::ceil(w.config.wall_search_beyond_m / gap)));
  const double reach = w.scale.wall_band_outside_m + stages * gap;
  for (std::size_t i = 0; i < w.cloud.size(); ++i) {
    const Eigen::Vector2d q = w.cloud.points[i].head<2>().cast<double>();
    const int room = w.room_of(w.cloud.points[i]);
    for (Retry& retry : retries) {
      if (room >= 0 && static_cast<std::size_t>(room) != retry.room) continue;
      const WallCandidate& c = w.rooms[retry.room].candidates[retry.line];
      const double u = (q - c.point).dot(c.direction), t = (q - c.point).dot(c.inward);
      if (u < c.u0 - w.config.wall_band_extension_m || u > c.u1 + w.config.wall_band_extension_m) continue;
      if (t > w.scale.wall_band_inside_m || t < -reach) continue;
      retry.band.push_back(i);
    }
  }
  parallel_for_each_index(retries.size(), w.config.threads, [&](std::size_t j) {
    const Retry& retry = retries[j];
    const RoomWork& room = w.rooms[retry.room];
    const WallCandidate& c = room.candidates[retry.line];
    const double zf = z_on(room.slabs.floor_plane, c.point), zc = z_on(room.slabs.ceiling_plane, c.point);
    for (int stage = 1; stage <= stages; ++stage) {
      const double outside = w.scale.wall_band_outside_m + stage * gap;
      std::vector<std::size_t> band;
      for (const std::size_t i : retry.band) {
        if ((w.cloud.points[i].head<2>().cast<double>() - c.point).dot(c.inward) >= -outside) band.push_back(i);
      }
      WallFit fit = detail::fit_wall(w.cloud, band, c, zf, zc, c.u1 - c.u0, w.config, w.scale,
                                     derive_seed(w.config.seed, retry.room, retry.line));
      const double offset = -(fit.plane.head<2>().dot(c.point) + fit.plane.w());
      spdlog::debug("structure: room-{} line {} refitted on a band {:.2f} m beyond its top view: {}{:.2f} m out", retry.room + 1,
                    retry.line, outside, fit.ok ? "a wall " : "nothing, ", fit.ok ? offset : 0.0);
      if (!fit.ok) continue;
      // The top-view line may run askew of the wall it stopped short of: fitted once more on
      // the band about the plane found, the whole wall's length holds the plane.
      std::vector<std::size_t> about;
      for (const std::size_t i : retry.band) {
        const double d = fit.plane.head<3>().dot(w.cloud.points[i].cast<double>()) + fit.plane.w();
        if (d < w.scale.wall_band_inside_m && d > -w.scale.wall_band_outside_m) about.push_back(i);
      }
      WallFit whole = detail::fit_wall(w.cloud, about, c, zf, zc, c.u1 - c.u0, w.config, w.scale,
                                       derive_seed(w.config.seed, retry.room, retry.line));
      const WallFit& found = whole.ok && whole.inliers >= fit.inliers ? whole : fit;
      if (is_face_of_another_room(w, room, found.plane, c.point)) {
        spdlog::debug("structure: room-{} line {}: that plane is another room's wall face; the line stays unfitted", retry.room + 1, retry.line);
        break;
      }
      room_fits[retry.room][retry.line] = found;
      break;
    }
  });
}

// 6a. Every wall of every room fitted at once, on the threads given.
std::vector<std::vector<WallFit>> fit_walls(const Work& w) {
  std::vector<std::vector<WallFit>> room_fits(w.rooms.size());
  std::vector<std::pair<std::size_t, std::size_t>> jobs;
  for (std::size_t r = 0; r < w.rooms.size(); ++r) {
    room_fits[r].resize(w.rooms[r].candidates.size());
    for (std::size_t k = 0; k < w.rooms[r].candidates.size(); ++k) jobs.emplace_back(r, k);
  }
  parallel_for_each_index(jobs.size(), w.config.threads, [&](std::size_t j) {
    const auto [r, k] = jobs[j];
    const RoomWork& room = w.rooms[r];
    const WallCandidate& c = room.candidates[k];
    const double zf = z_on(room.slabs.floor_plane, c.point), zc = z_on(room.slabs.ceiling_plane, c.point);
    room_fits[r][k] = detail::fit_wall(w.cloud, w.bands[static_cast<std::size_t>(room.wall_index[k])], c, zf, zc, c.u1 - c.u0, w.config,
                                       w.scale, derive_seed(w.config.seed, r, k));
  });
  refit_beyond_the_top_view(w, room_fits);
  return room_fits;
}

// The wall lines of one room with their fits, pruned (6b) until each corner is a true one.
struct RoomLines {
  RoomWork& room;
  std::vector<WallFit> fits;
  const Work& w;

  std::size_t size() const { return room.candidates.size(); }
  double length(std::size_t k) const { return room.candidates[k].u1 - room.candidates[k].u0; }
  // A line's first and last top-view points, in the outline's order.
  Eigen::Vector2d first_point(std::size_t k) const {
    const WallCandidate& c = room.candidates[k];
    return c.point + c.u0 * c.direction;
  }
  Eigen::Vector2d last_point(std::size_t k) const {
    const WallCandidate& c = room.candidates[k];
    return c.point + c.u1 * c.direction;
  }
  Eigen::Vector4d plane(std::size_t k) const {
    const WallCandidate& c = room.candidates[k];
    Eigen::Vector4d p;
    if (fits[k].ok) p = fits[k].plane;
    else p << c.inward.x(), c.inward.y(), 0.0, -c.inward.dot(c.point);
    return p;
  }
  // A candidate's top-view midpoint moved onto its plane (the raster is coarser than the plane).
  Eigen::Vector2d on_plane(std::size_t k) const {
    const Eigen::Vector4d p = plane(k);
    const Eigen::Vector2d n = p.head<2>();
    const Eigen::Vector2d q = room.candidates[k].point;
    return q - (n.dot(q) + p.w()) / n.squaredNorm() * n;
  }
  // Planes k and j as one wall: parallel, and j's midpoint on k's plane within the tolerance.
  bool one_wall(std::size_t k, std::size_t j) const {
    const Eigen::Vector4d a = plane(k), b = plane(j);
    const Eigen::Vector2d na = a.head<2>().normalized(), nb = b.head<2>().normalized();
    const double offset = std::abs(na.dot(on_plane(j)) + a.w() / a.head<2>().norm());
    const double tolerance = std::max(w.config.collinear_offset_pixels * w.grid.pixel, w.config.collinear_offset_sigmas * w.scale.noise_m);
    return na.dot(nb) > std::cos(deg(w.config.collinear_angle_deg)) && offset < tolerance;
  }
  // Points of line k's band between floor and ceiling within `threshold` of `plane`, leaving out
  // those behind `front` (the far face of a wall: the room beyond it) when given.
  std::size_t band_points_on(std::size_t k, const Eigen::Vector4d& plane, double threshold, const WallFit* front = nullptr) const {
    std::size_t n = 0;
    for_points_on(k, plane, threshold, front, [&](const Eigen::Vector3d&) { ++n; });
    return n;
  }
  // Calls `visit` with each of line k's band points between floor and ceiling within
  // `threshold` of `plane` (and not behind `front`, when given).
  template <typename Visit>
  void for_points_on(std::size_t k, const Eigen::Vector4d& plane, double threshold, const WallFit* front, Visit visit) const {
    const WallCandidate& c = room.candidates[k];
    const double zf = z_on(room.slabs.floor_plane, c.point) + w.scale.slab_clearance_m;
    const double zc = z_on(room.slabs.ceiling_plane, c.point) - w.scale.slab_clearance_m;
    for (const std::size_t i : w.bands[static_cast<std::size_t>(room.wall_index[k])]) {
      const Eigen::Vector3d p = w.cloud.points[i].cast<double>();
      if (p.z() <= zf || p.z() >= zc || std::abs(plane.head<3>().dot(p) + plane.w()) >= threshold) continue;
      if (front && front->plane.head<3>().dot(p) + front->plane.w() < -front->threshold) continue;
      visit(p);
    }
  }
  // Line k is the end of its neighbour j's wall, which the top view drew askew at a ragged
  // corner: j's plane holds at least as many of k's band points as k's own plane does, and
  // enough to pin a plane. Points behind j's plane are the far face of that wall (the room
  // beyond, which an askew band reaches into), not k's. (A real oblique wall's points lie off
  // j's plane but at the corner.)
  bool end_of(std::size_t k, std::size_t j) const {
    if (!fits[j].ok || length(k) >= length(j)) return false;
    const Eigen::Vector2d dk = room.candidates[k].direction.normalized(), dj = room.candidates[j].direction.normalized();
    if (std::abs(dk.dot(dj)) < std::cos(deg(w.config.wall_end_max_angle_deg))) return false;
    const std::size_t on_neighbour = band_points_on(k, plane(j), fits[j].threshold);
    const std::size_t on_own = fits[k].ok ? band_points_on(k, plane(k), fits[k].threshold, &fits[j]) : 0;
    spdlog::debug("structure: line {} ({:.2f} m) beside line {} ({:.2f} m): {} band points on its own plane (in front of the "
                  "neighbour's), {} on the neighbour's", k, length(k), j, length(j), on_own, on_neighbour);
    return on_neighbour >= std::max<std::size_t>(on_own, 30);
  }
  // The top-view centroid of line k's band points between floor and ceiling on its plane.
  Eigen::Vector2d centroid_on_plane(std::size_t k) const {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    std::size_t n = 0;
    for_points_on(k, fits[k].plane, fits[k].threshold, nullptr, [&](const Eigen::Vector3d& p) {
      sum += p.head<2>();
      ++n;
    });
    return n > 0 ? Eigen::Vector2d(sum / static_cast<double>(n)) : on_plane(k);
  }
  // Line k is the far face of its neighbour j's wall: parallel to j, shorter, behind j's plane
  // (outside the room) by more than j's threshold, and none of its band's points on its plane
  // in front of j's. From inside the room nothing behind the plane of its wall is seen, but a
  // sparse near face lets the top view reach into the wall, and the band then holds the face
  // the room beyond shows (a niche would be bounded by backed sides, which an unbacked run is
  // not).
  bool far_face_of(std::size_t k, std::size_t j) const {
    if (!fits[k].ok || !fits[j].ok || length(k) >= length(j)) return false;
    const Eigen::Vector4d a = plane(k), b = plane(j);
    if (a.head<2>().normalized().dot(b.head<2>().normalized()) < std::cos(deg(w.config.collinear_angle_deg))) return false;
    if (overlap_along(k, j) < 0.5 * length(k)) return false;  // beside j, not behind it: a step of the room's outline
    const Eigen::Vector2d mid = on_plane(k);
    const double behind = -(b.head<2>().dot(mid) + b.w()) / b.head<2>().norm();
    if (behind <= fits[j].threshold) return false;
    const std::size_t in_front = band_points_on(k, a, fits[k].threshold, &fits[j]);
    spdlog::debug("structure: line {} ({:.2f} m) lies {:.3f} m behind line {} ({:.2f} m); {} of its points in front of it", k, length(k),
                  behind, j, length(j), in_front);
    return in_front == 0;
  }
  // How much of line k's top-view extent lies alongside line j's, measured along j.
  double overlap_along(std::size_t k, std::size_t j) const {
    const WallCandidate& a = room.candidates[k];
    const WallCandidate& b = room.candidates[j];
    const Eigen::Vector2d d = b.direction.normalized();
    const double s0 = d.dot(a.point + a.u0 * a.direction - b.point), s1 = d.dot(a.point + a.u1 * a.direction - b.point);
    return std::max(0.0, std::min(std::max(s0, s1), b.u1) - std::max(std::min(s0, s1), b.u0));
  }
  // Whether some station of the room lies in front of line k's face, off its plane by more than
  // a grazing angle: a face turned away from every station leaves no point however real it is.
  bool faced_by_a_station(std::size_t k) const {
    constexpr double kGrazingDeg = 5.0;
    const WallCandidate& c = room.candidates[k];
    for (const int s : room.region.stations) {
      if (s < 0 || static_cast<std::size_t>(s) >= w.stations.size()) continue;
      const Eigen::Vector2d to_station = w.stations[static_cast<std::size_t>(s)].head<2>() - c.point;
      if (c.inward.dot(to_station) > std::sin(deg(kGrazingDeg)) * to_station.norm()) return true;
    }
    return false;
  }
  // Line k's plane is a face of another room's wall, turned the other way: the far face of a
  // wall between rooms, which a ragged top view reaches through at its end (the school's
  // corridor west end at 1 deg, its last 1.8 m 0.15 m behind the corridor's face).
  bool face_of_another_room(std::size_t k) const { return is_face_of_another_room(w, room, plane(k), on_plane(k)); }
  void erase(std::size_t k) {
    room.candidates.erase(room.candidates.begin() + static_cast<std::ptrdiff_t>(k));
    room.wall_index.erase(room.wall_index.begin() + static_cast<std::ptrdiff_t>(k));
    fits.erase(fits.begin() + static_cast<std::ptrdiff_t>(k));
  }
};

// A wall line some surface backs: a fitted plane, or one with too few points to fit (a short
// stretch seen at a grazing angle is still a wall). With no planar patch near it, or none
// along it, nothing was seen there: the outline only closes where the data ends.
bool observed(const WallFit& fit) { return fit.ok || fit.inliers > 0; }

// A fitted line on the face of another room's wall, behind a parallel wall line of this room
// (by more than that one's threshold, less than a wall's thickness), is that wall's far face
// seen through a sparse near face: the sparse school's corridor, its north face 30 m from the
// nearest stations, whose ragged top view drew a 0.61 m line 12 deg askew into the wall and
// fitted classroom 5's face 0.12 m behind (a false wall, and the corridor's wall in three).
// Such a line is left unfitted and goes with the lines no surface backs. A wall thinner than
// the collinear tolerance (6 cm there) between this room and the next would look the same.
void unfit_far_faces(RoomLines& lines) {
  const double parallel = std::cos(deg(lines.w.config.collinear_angle_deg));
  for (std::size_t k = 0; k < lines.size(); ++k) {
    if (!lines.fits[k].ok || !lines.face_of_another_room(k)) continue;
    const Eigen::Vector2d n = lines.plane(k).head<2>().normalized(), mid = lines.on_plane(k);
    for (std::size_t j = 0; j < lines.size(); ++j) {
      if (j == k || !lines.fits[j].ok) continue;
      const Eigen::Vector4d b = lines.plane(j);
      if (b.head<2>().normalized().dot(n) < parallel) continue;
      // Behind j where j is: a short line's plane drawn 30 m on is askew by centimetres.
      const WallCandidate& cj = lines.room.candidates[j];
      const double along = cj.direction.normalized().dot(mid - cj.point);
      if (along < cj.u0 - lines.w.config.max_wall_thickness || along > cj.u1 + lines.w.config.max_wall_thickness) continue;
      const double behind = -(b.head<2>().dot(mid) + b.w()) / b.head<2>().norm();
      if (behind <= lines.fits[j].threshold || behind >= lines.w.config.max_wall_thickness) continue;
      spdlog::debug("structure: line {} ({:.2f} m) is another room's wall face, {:.3f} m behind line {}; unfitted", k, lines.length(k), behind, j);
      lines.fits[k].ok = false;
      lines.fits[k].inliers = 0;
      lines.fits[k].why = "its plane is the far face of the wall, another room's face, " + fmt("%.2f m", behind) + " behind this room's wall line " +
                          std::to_string(j);
      break;
    }
  }
}

// A step no station saw stands where the wall on the room's side of it ends: that end is the
// corner the room wraps around, in every station's view, where the other wall's start lies in
// its shadow. Its last points along the wall (the third from the end, past a stray mixed pixel)
// place the step better than the top view's pixels.
void place_hidden_step(RoomLines& lines, std::size_t k) {
  const std::size_t m = lines.size();
  const std::size_t before = (k + m - 1) % m, after = (k + 1) % m;
  WallCandidate& step = lines.room.candidates[k];
  const Eigen::Vector2d end_a = lines.last_point(before), start_b = lines.first_point(after);
  const bool after_in_front = (start_b - end_a).dot(lines.plane(before).head<2>().normalized()) > 0.0;
  const std::size_t front = after_in_front ? after : before;
  const Eigen::Vector2d along = lines.room.candidates[before].direction.normalized();
  std::vector<double> u;
  lines.for_points_on(front, lines.plane(front), lines.fits[front].threshold, nullptr,
                      [&](const Eigen::Vector3d& p) { u.push_back(along.dot(p.head<2>() - step.point)); });
  constexpr std::size_t kPastStrays = 2;
  if (u.size() <= 10 * kPastStrays) return;
  // The front wall after the step starts there (its smallest u); before it, it ends there.
  if (after_in_front) {
    std::nth_element(u.begin(), u.begin() + kPastStrays, u.end());
  } else {
    std::nth_element(u.begin(), u.begin() + kPastStrays, u.end(), std::greater<>());
  }
  const double shift = u[kPastStrays];
  step.point += shift * along;
  spdlog::debug("structure: a hidden step placed where line {} {}, {:.3f} m from its top view", front, after_in_front ? "starts" : "ends", shift);
}

// A step the top view put between two parallel walls that no wall surface backs was the
// raster's raggedness: it goes, and so does the shorter of the two, the longer one's wall.
// So does a step to a shorter line no surface backs at all, whatever the step's own fit: it
// joins a wall to nothing (a 0.22 m spur at a classroom corner of the 1 deg school, whose
// 0.21 m step caught 37 points of the corner 8.6 deg askew and stood as a false wall).
// A step that faces away from every station of the room between two fitted walls that are not
// one stays, unobserved: the outline steps there though nothing could be seen of it (a wall
// stepping out 0.12 m, the step turned away from both stations: trap-stepped-wall).
void drop_unbacked_steps(RoomLines& lines) {
  for (std::size_t k = 0; k < lines.size() && lines.size() > 3;) {
    const std::size_t m = lines.size();
    const std::size_t before = (k + m - 1) % m, after = (k + 1) % m;
    const std::size_t shorter = lines.length(before) < lines.length(after) ? before : after;
    const bool hidden_step = !lines.fits[k].ok && lines.fits[before].ok && lines.fits[after].ok && !lines.one_wall(before, after) &&
                             !lines.faced_by_a_station(k) && !lines.face_of_another_room(before) && !lines.face_of_another_room(after);
    if (!lines.room.candidates[k].step || (lines.fits[k].ok && observed(lines.fits[shorter]))) {
      ++k;
      continue;
    }
    if (hidden_step) {
      spdlog::debug("structure: hidden step {} at ({:.2f}, {:.2f}), {:.2f} m, between line {} ({:.2f} m, {} inliers) and line {} ({:.2f} m, {} inliers)",
                    k, lines.room.candidates[k].point.x(), lines.room.candidates[k].point.y(), lines.length(k), before, lines.length(before),
                    lines.fits[before].inliers, after, lines.length(after), lines.fits[after].inliers);
      lines.fits[k].why = "a step between two parallel walls that faces away from every station of the room, drawn where the wall on the "
                          "room's side of it ends";
      place_hidden_step(lines, k);
      ++k;
      continue;
    }
    std::vector<std::size_t> gone = {k, shorter};
    std::sort(gone.rbegin(), gone.rend());
    for (std::size_t g : gone) lines.erase(g);
    k = 0;
  }
}

// A run of lines no wall surface backs (no planar patch, no point on its plane) is the
// raster's raggedness at a corner or a door when the backed lines on either side close the
// outline without it: they meet near it, they are one line, or the shorter is the end of the
// longer's wall drawn askew (merged below). Otherwise it stays, said so.
void drop_unbacked_lines(RoomLines& lines, const std::string& room_id, std::vector<std::string>& notes) {
  const StructureConfig& config = lines.w.config;
  for (bool dropped = true; dropped;) {
    dropped = false;
    const std::size_t m = lines.size();
    for (std::size_t k = 0; k < m && !dropped; ++k) {
      const std::size_t before = (k + m - 1) % m;
      if (lines.fits[k].ok || !lines.fits[before].ok) continue;  // k does not start a run
      std::size_t count = 1;
      while (!lines.fits[(k + count) % m].ok) ++count;
      const std::size_t after = (k + count) % m;
      if (m - count < 3 || before == after) continue;
      double run_length = 0.0;
      Eigen::Vector2d run_mid = Eigen::Vector2d::Zero();
      for (std::size_t i = 0; i < count; ++i) {
        run_length += lines.length((k + i) % m);
        run_mid += lines.length((k + i) % m) * lines.room.candidates[(k + i) % m].point;
      }
      run_mid /= std::max(run_length, 1e-9);
      const Eigen::Vector4d a = lines.plane(before), b = lines.plane(after);
      const double normals_dot = a.head<2>().normalized().dot(b.head<2>().normalized());
      const double z_mid = 0.5 * (z_on(lines.room.slabs.floor_plane, run_mid) + z_on(lines.room.slabs.ceiling_plane, run_mid));
      Eigen::Vector2d corner;
      const bool crossing = intersect(line_at(a, z_mid), line_at(b, z_mid), config.min_corner_angle_deg, corner);
      // A neighbour fitted away from its top-view line (found beyond it) moves the corner as far.
      const double moved = std::max((lines.on_plane(before) - lines.room.candidates[before].point).norm(),
                                    (lines.on_plane(after) - lines.room.candidates[after].point).norm());
      const double reach = 0.5 * run_length + std::max(config.corner_reach_m, config.corner_reach_fraction * run_length) + moved;
      const bool meet_near = std::abs(normals_dot) < std::cos(deg(config.corner_angle_deg)) && crossing && (corner - run_mid).norm() < reach;
      const bool one_line = lines.one_wall(before, after);
      const bool wall_end = !one_line && !meet_near && (lines.end_of(before, after) || lines.end_of(after, before));
      const bool far_before = !one_line && !meet_near && !wall_end && lines.far_face_of(before, after);
      const bool far_after = !one_line && !meet_near && !wall_end && !far_before && lines.far_face_of(after, before);
      spdlog::debug("structure: unbacked run of {} from line {} ({:.2f} m): neighbours' normals dot {:.5f}, corner {:.2f} m away{}{}", count,
                    k, run_length, normals_dot, crossing ? (corner - run_mid).norm() : -1.0, wall_end ? ", one the end of the other's wall" : "",
                    far_before || far_after ? ", one the far face of the other's wall" : "");
      if (!one_line && !meet_near && !wall_end && !far_before && !far_after) continue;
      std::vector<std::size_t> gone;
      for (std::size_t i = 0; i < count; ++i) gone.push_back((k + i) % m);
      if (far_before || far_after) gone.push_back(far_before ? before : after);
      if (m - gone.size() < 3) continue;
      const char* why = one_line ? "are one wall"
                        : wall_end ? "are one wall, the shorter its end drawn askew"
                        : meet_near ? "meet at a corner"
                                    : "are one wall: the shorter is its far face, seen from the room beyond";
      for (std::size_t i = count; i-- > 0;) {
        const std::size_t g = (k + i) % m;
        notes.push_back(room_id + ": a top-view line of " + fmt("%.2f m", lines.length(g)) + " that no wall surface backs (" + lines.fits[g].why +
                        ") is dropped; the walls on either side " + why);
      }
      if (far_before || far_after) {
        notes.push_back(room_id + ": a wall line of " + fmt("%.2f m", lines.length(gone.back())) +
                        " behind its neighbour's plane, joined to it by no surface, is the far face of that wall seen from the room beyond; dropped");
      }
      std::sort(gone.rbegin(), gone.rend());
      for (const std::size_t g : gone) lines.erase(g);
      dropped = true;
    }
  }
}

// Consecutive lines whose planes came out as one (a spur of the top view whose band held the
// neighbour's wall), or a short line whose band lies on its neighbour's plane (the wall's end,
// drawn askew): the shorter goes, so that every corner is a real intersection.
void merge_collinear_lines(RoomLines& lines) {
  for (std::size_t k = 0; k < lines.size() && lines.size() > 3;) {
    const std::size_t next = (k + 1) % lines.size();
    if (lines.one_wall(k, next) || lines.end_of(k, next) || lines.end_of(next, k)) {
      lines.erase(lines.length(k) < lines.length(next) ? k : next);
      k = 0;
      continue;
    }
    ++k;
  }
}

// 6b'. The storey's axes and the walls aligned with them (seed 000, "Manhattan World Fitting",
// there applied to every plane): here only a wall whose fitted direction lies within
// axis_alignment_sigmas of its own uncertainty from an axis, so that what the data can tell
// apart keeps its own direction. A short face's direction is poorly pinned by its points (a
// 0.25 m pilaster face at 10 mm noise: about 1.3 deg, one sigma); the storey's long walls pin
// the axes to thousandths of a degree.
// The slope of a line fitted to N points with spread s along it (their standard deviation),
// each off by sigma: sigma / (s sqrt(N)); points spread evenly over a length L have s = L/sqrt(12).
double direction_sigma(const WallFit& fit, double spread) {
  if (!fit.ok || fit.inliers < 3 || !(spread > 0.0)) return std::numeric_limits<double>::infinity();
  return std::max(fit.sigma, 1e-4) / (spread * std::sqrt(static_cast<double>(fit.inliers)));
}

// The spread for the test of one wall against the axes: the inliers' own (the fit leaves out
// the ends, a quarter of a short face each side, and the points cluster where the stations see
// the face best: the noisy trap corridor's 0.21 m pilaster side is 2.7 deg one sigma, not the
// 1.0 deg its length gives, and it stood 3.24 deg off). The axes keep the weights by length,
// which the long walls dominate either way (by spread they moved 1e-5 rad on the living room,
// and that alone turned its chair C3 from found to missed: a fragility of the chair's leg spots).
double spread_of_length(double length) { return length / std::sqrt(12.0); }

// The axes: from the best-pinned wall, then the weighted four-fold mean (1/sigma^2) of the
// walls within kAxisCapture of them, twice: a chamfer or a 45 deg wall votes for no axis.
std::optional<double> storey_axes(const Work& w, const std::vector<std::vector<WallFit>>& room_fits) {
  if (!w.config.vertical_walls || !(w.config.axis_alignment_sigmas > 0.0)) return std::nullopt;
  constexpr double kAxisCapture = 5.0 * M_PI / 180.0;
  struct Direction {
    double theta, weight;
  };
  std::vector<Direction> walls;
  for (std::size_t r = 0; r < w.rooms.size(); ++r) {
    for (std::size_t k = 0; k < room_fits[r].size(); ++k) {
      const WallFit& f = room_fits[r][k];
      const double sigma = direction_sigma(f, spread_of_length(w.rooms[r].candidates[k].u1 - w.rooms[r].candidates[k].u0));
      if (std::isfinite(sigma)) walls.push_back({std::atan2(f.plane.y(), f.plane.x()), 1.0 / (sigma * sigma)});
    }
  }
  if (walls.empty()) return std::nullopt;
  double axes = std::max_element(walls.begin(), walls.end(), [](const Direction& a, const Direction& b) { return a.weight < b.weight; })->theta;
  for (int pass = 0; pass < 2; ++pass) {
    double c = 0.0, s = 0.0;
    for (const Direction& d : walls) {
      if (std::abs(std::remainder(d.theta - axes, 0.5 * M_PI)) > kAxisCapture) continue;
      c += d.weight * std::cos(4.0 * d.theta);  // four-fold: the axes modulo 90 deg
      s += d.weight * std::sin(4.0 * d.theta);
    }
    axes = 0.25 * std::atan2(s, c);
  }
  return axes;
}

void align_with_axes(RoomLines& lines, std::optional<double> axes, const std::string& room_id, std::vector<std::string>& notes) {
  if (!axes) return;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    WallFit& fit = lines.fits[k];
    const double sigma = direction_sigma(fit, fit.along_spread > 0.0 ? fit.along_spread : spread_of_length(lines.length(k)));
    if (!std::isfinite(sigma)) continue;
    const double theta = std::atan2(fit.plane.y(), fit.plane.x());
    const double to_axis = std::remainder(*axes - theta, 0.5 * M_PI);
    if (std::abs(to_axis) >= lines.w.config.axis_alignment_sigmas * sigma || std::abs(to_axis) < 1e-9) continue;
    const Eigen::Vector2d pivot = lines.centroid_on_plane(k);
    const Eigen::Vector2d n = Eigen::Rotation2Dd(to_axis) * Eigen::Vector2d(fit.plane.x(), fit.plane.y());
    fit.plane << n.x(), n.y(), 0.0, -n.dot(pivot);
    if (std::abs(to_axis) >= deg(0.05)) {
      notes.push_back(room_id + ": wall line " + std::to_string(k) + " (" + fmt("%.2f m", lines.length(k)) + ") aligned with the storey's axes, " +
                      fmt("%.2f deg off, within %.0f sigmas of its fit", std::abs(to_axis) * 180.0 / M_PI, lines.w.config.axis_alignment_sigmas) +
                      fmt(" (%.2f deg)", sigma * 180.0 / M_PI));
    }
  }
}

// 6c. Corners (consecutive walls intersected at mid height) and the walls between them,
// named from the corner with the lowest y (then x), counter-clockwise. Two consecutive walls
// left parallel (a step no top-view line found) are joined across the step by an unobserved
// face at the top view's junction, so that the room keeps its walls.
void close_outline(const RoomLines& lines, Room& room, BuildingModel& model) {
  struct Side {
    Eigen::Vector4d plane;
    WallFit fit;
    Eigen::Vector2d point;  // top-view midpoint, for the height of its corners
  };
  const RoomWork& work = lines.room;
  const auto z_mid_at = [&](const Eigen::Vector2d& p) { return 0.5 * (z_on(work.slabs.floor_plane, p) + z_on(work.slabs.ceiling_plane, p)); };
  std::vector<Side> sides;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    sides.push_back({lines.plane(k), lines.fits[k], work.candidates[k].point});
    if (!lines.fits[k].ok) {
      model.notes.push_back(room.id + ": wall line " + std::to_string(k) + " (" + fmt("%.2f m", lines.length(k)) +
                            ") has no fitted plane: " + lines.fits[k].why +
                            (observed(lines.fits[k]) ? "; kept at its top-view position"
                                                     : "; the outline is closed there by an unobserved boundary rather than a wall"));
    }
    const std::size_t next = (k + 1) % lines.size();
    Eigen::Vector2d corner;
    const Eigen::Vector4d a = lines.plane(k), b = lines.plane(next);
    const Eigen::Vector2d mid = 0.5 * (work.candidates[k].point + work.candidates[next].point);
    if (lines.size() < 3 || intersect(line_at(a, z_mid_at(mid)), line_at(b, z_mid_at(mid)), lines.w.config.min_corner_angle_deg, corner)) continue;
    const Eigen::Vector2d end_a = lines.last_point(k), start_b = lines.first_point(next);
    const Eigen::Vector2d na = a.head<2>().normalized();
    const double step = (start_b - end_a).dot(na);  // positive into the room
    const Eigen::Vector2d along = step >= 0.0 ? na : Eigen::Vector2d(-na);
    const Eigen::Vector2d inward(-along.y(), along.x());
    const Eigen::Vector2d junction = 0.5 * (end_a + start_b);
    Side across{Eigen::Vector4d(inward.x(), inward.y(), 0.0, -inward.dot(junction)), WallFit{}, junction};
    across.fit.why = "walls " + std::to_string(k) + " and " + std::to_string(next) + " are parallel where they meet, " +
                     fmt("%.2f m apart", std::abs(step)) + ", and no line was found across the step";
    model.notes.push_back(room.id + ": " + across.fit.why + "; the outline is closed across it at the top view's junction, an unobserved face");
    sides.push_back(across);
  }
  const std::size_t n = sides.size();
  if (n < 3) return;
  std::vector<Eigen::Vector2d> corners(n);  // corner k joins side k and side k+1
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t next = (k + 1) % n;
    const Eigen::Vector2d mid = 0.5 * (sides[k].point + sides[next].point);
    const double z_mid = z_mid_at(mid);
    if (!intersect(line_at(sides[k].plane, z_mid), line_at(sides[next].plane, z_mid), lines.w.config.min_corner_angle_deg, corners[k])) {
      model.notes.push_back(room.id + ": walls " + std::to_string(k) + " and " + std::to_string(next) +
                            " do not meet at a corner; the room's outline is left open");
      return;
    }
  }
  std::size_t first = 0;
  for (std::size_t k = 1; k < n; ++k) {
    const auto& a = corners[(k + n - 1) % n];
    const auto& b = corners[(first + n - 1) % n];
    if (a.y() < b.y() - 0.01 || (std::abs(a.y() - b.y()) <= 0.01 && a.x() < b.x())) first = k;
  }
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t k = (first + j) % n;
    Wall w;
    w.id = room.id + "/w" + std::to_string(j);
    w.room = room.id;
    w.plane = sides[k].plane;
    w.start = corners[(k + n - 1) % n];
    w.end = corners[k];
    w.width = (w.end - w.start).norm();
    const Eigen::Vector2d mid = 0.5 * (w.start + w.end);
    w.height = z_on(work.slabs.ceiling_plane, mid) - z_on(work.slabs.floor_plane, mid);
    w.inliers = sides[k].fit.inliers;
    w.delta = sides[k].fit.delta;
    w.rms = sides[k].fit.rms;
    w.observed = observed(sides[k].fit);
    w.previous = room.id + "/w" + std::to_string((j + n - 1) % n);
    w.next = room.id + "/w" + std::to_string((j + 1) % n);
    room.walls.push_back(static_cast<int>(model.walls.size()));
    room.outline.push_back(w.start);
    model.walls.push_back(w);
  }
}

// 6. The rooms with their walls.
void model_rooms(Work& w) {
  std::vector<std::vector<WallFit>> room_fits = fit_walls(w);
  const std::optional<double> axes = storey_axes(w, room_fits);
  for (std::size_t r = 0; r < w.rooms.size(); ++r) {
    RoomWork& work = w.rooms[r];
    Room room;
    room.id = "room-" + std::to_string(r + 1);
    room.stations = work.region.stations;
    room.floor_plane = work.slabs.floor_plane;
    room.ceiling_plane = work.slabs.ceiling_plane;
    RoomLines lines{work, std::move(room_fits[r]), w};
    for (std::size_t k = 0; k < lines.size(); ++k) {
      const WallCandidate& c = work.candidates[k];
      const Eigen::Vector4d& plane = lines.fits[k].plane;
      spdlog::debug("structure: {} line {} at ({:.2f}, {:.2f}) dir ({:.3f}, {:.3f}) {:.2f} m: {} inliers {} sigma {:.4f} plane ({:.4f}, "
                    "{:.4f}, {:.4f}) {}", room.id, k, c.point.x(), c.point.y(), c.direction.x(), c.direction.y(), lines.length(k),
                    lines.fits[k].ok ? "fit" : "no fit", lines.fits[k].inliers, lines.fits[k].sigma, plane.x(), plane.y(), plane.w(),
                    lines.fits[k].why);
    }
    unfit_far_faces(lines);
    drop_unbacked_steps(lines);
    drop_unbacked_lines(lines, room.id, w.model.notes);
    merge_collinear_lines(lines);
    align_with_axes(lines, axes, room.id, w.model.notes);
    close_outline(lines, room, w.model);
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    for (const auto& p : room.outline) centroid += p;
    if (!room.outline.empty()) centroid /= static_cast<double>(room.outline.size());
    double area = 0.0;
    for (std::size_t k = 0; k < room.outline.size(); ++k) {
      const auto& a = room.outline[k];
      const auto& b = room.outline[(k + 1) % room.outline.size()];
      area += 0.5 * (a.x() * b.y() - a.y() * b.x());
    }
    room.area = room.outline.empty() ? work.region.area : area;
    room.floor_z = z_on(room.floor_plane, centroid);
    room.ceiling_z = z_on(room.ceiling_plane, centroid);
    w.model.rooms.push_back(room);
  }
}

// 7. Volumetric walls: faces of two rooms, anti-parallel and a wall's thickness apart.
void pair_volumetric_walls(BuildingModel& model, const StructureConfig& config) {
  for (std::size_t a = 0; a < model.walls.size(); ++a) {
    for (std::size_t b = a + 1; b < model.walls.size(); ++b) {
      const Wall& wa = model.walls[a];
      const Wall& wb = model.walls[b];
      if (wa.room == wb.room || !wa.observed || !wb.observed) continue;
      const Eigen::Vector2d na = wa.plane.head<2>().normalized(), nb = wb.plane.head<2>().normalized();
      if (na.dot(nb) > -std::cos(deg(config.volumetric_angle_deg))) continue;
      const Eigen::Vector2d mb = 0.5 * (wb.start + wb.end), ma = 0.5 * (wa.start + wa.end);
      const double behind_a = -(na.dot(mb) + wa.plane.w() / wa.plane.head<2>().norm());
      const double behind_b = -(nb.dot(ma) + wb.plane.w() / wb.plane.head<2>().norm());
      const double thickness = 0.5 * (behind_a + behind_b);
      if (thickness < config.min_wall_thickness || thickness > config.max_wall_thickness) continue;
      const Eigen::Vector2d dir = (wa.end - wa.start).normalized();
      const double s0 = (wb.start - wa.start).dot(dir), s1 = (wb.end - wa.start).dot(dir);
      const double overlap = std::min(wa.width, std::max(s0, s1)) - std::max(0.0, std::min(s0, s1));
      if (overlap < config.min_volumetric_overlap_m) continue;
      model.volumetric_walls.push_back({"vw" + std::to_string(model.volumetric_walls.size() + 1), wa.id, wb.id, thickness, overlap});
    }
  }
}

struct ColumnSeen {
  detail::ColumnCandidate shape;
  std::size_t room;
  std::array<std::size_t, 4> band_points{0, 0, 0, 0};  // supports in 4 height bands, floor to ceiling
};

// 8a. Candidates from each room's top slice, with the points supporting them by height.
std::vector<ColumnSeen> column_candidates(const Work& w) {
  std::vector<ColumnSeen> seen;
  for (std::size_t r = 0; r < w.rooms.size(); ++r) {
    for (const auto& c : detail::find_column_candidates(w.cloud, w.rooms[r].slice, w.grid, w.rooms[r].region.mask, w.config)) {
      seen.push_back({c, r, {}});
    }
  }
  if (seen.empty()) return seen;
  const double tolerance = w.config.column_surface_tolerance_m;
  for (const auto& p : w.cloud.points) {
    for (auto& c : seen) {
      const double reach = (c.shape.shape == Column::Shape::circle ? c.shape.radius : 0.5 * c.shape.size.norm()) + 0.05;  // a box test first
      if (std::abs(p.x() - c.shape.center.x()) > reach || std::abs(p.y() - c.shape.center.y()) > reach) continue;
      if (detail::distance_to_column(c.shape, p.head<2>().cast<double>()) > tolerance) continue;
      const Slabs& s = w.rooms[c.room].slabs;
      // Four bands from 0.1 m above the floor to 0.4 m below the ceiling.
      const double h = detail::height_above(s.floor_plane, p), H = s.ceiling_z - s.floor_z;
      const int band = static_cast<int>(std::floor(4.0 * (h - 0.1) / (H - 0.5)));
      if (band >= 0 && band < 4) ++c.band_points[static_cast<std::size_t>(band)];
    }
  }
  return seen;
}

// 8. Columns: the candidates that stand the full height.
void find_columns(Work& w) {
  BuildingModel& model = w.model;
  for (const auto& c : column_candidates(w)) {
    const auto bands_seen =
        std::count_if(c.band_points.begin(), c.band_points.end(), [&](std::size_t k) { return k >= w.config.column_band_min_points; });
    if (bands_seen < w.config.column_min_bands) {
      model.notes.push_back(fmt("a column-like section at (%.2f, %.2f) does not reach the floor; not a free column", c.shape.center.x(),
                                c.shape.center.y()));
      continue;
    }
    Column col;
    Room& room = model.rooms[c.room];
    col.id = room.id + "/k" + std::to_string(room.columns.size() + 1);
    col.room = room.id;
    col.shape = c.shape.shape;
    col.center = c.shape.center;
    col.radius = c.shape.radius;
    col.size = c.shape.size;
    col.yaw = c.shape.yaw;
    col.fit_rms = c.shape.rms;
    col.points = c.shape.points;
    col.z0 = z_on(room.floor_plane, col.center);
    col.z1 = z_on(room.ceiling_plane, col.center);
    room.columns.push_back(static_cast<int>(model.columns.size()));
    model.columns.push_back(col);
  }
}

// 9. B-Rep per room.
void build_breps(BuildingModel& model) {
  for (Room& room : model.rooms) {
    if (room.walls.empty()) continue;
    std::vector<Column> columns;
    for (const int k : room.columns) columns.push_back(model.columns[static_cast<std::size_t>(k)]);
    auto brep = build_room_brep(room, model.walls, columns);
    if (!brep) {
      model.notes.push_back(room.id + ": no B-Rep: " + brep.error().message);
      continue;
    }
    room.brep = std::move(brep).value();
  }
}

}  // namespace

Result<BuildingModel> extract_structure(const PointCloud& cloud, const std::vector<Eigen::Vector3d>& stations,
                                        const StructureConfig& given) {
  if (Status s = check_input(cloud, stations); !s) return s.error();
  BuildingModel model;
  const StructureScale scale = structure_scale(cloud, given);
  model.scale = scale.summary();
  model.point_spacing_p90 = scale.spacing_p90_m;
  spdlog::debug("structure: {}", model.scale);
  Work w{cloud, stations, adapted(given, scale), scale, model, {}, {}, {}, {}, {}, {}, {}, {}};
  if (Status s = find_storey_slabs(w); !s) return s.error();
  if (Status s = find_rooms(w); !s) return s.error();
  fit_room_slabs(w);
  find_wall_candidates(w);
  label_wall_bands(w);
  assign_points(w);
  model_rooms(w);
  pair_volumetric_walls(model, w.config);
  find_columns(w);
  build_breps(model);
  return model;
}

}  // namespace tlsbim::proc

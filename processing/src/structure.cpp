// extract_structure: the steps of the paper's "Modeling of room structure" in order, each
// removing what it explains (floor/ceiling slabs, walls) before the next looks (columns).
#include "tlsbim/processing/structure.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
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

bool intersect(const Eigen::Vector3d& l1, const Eigen::Vector3d& l2, Eigen::Vector2d& p) {
  const double det = l1.x() * l2.y() - l1.y() * l2.x();
  if (std::abs(det) < std::sin(5.0 * M_PI / 180.0)) return false;
  p = {(l1.y() * l2.z() - l2.y() * l1.z()) / det, (l2.x() * l1.z() - l1.x() * l2.z()) / det};
  return true;
}

Grid grid_over_ceiling(const PointCloud& cloud, const Slabs& slabs, double pixel) {
  std::vector<float> xs, ys;
  const std::size_t stride = std::max<std::size_t>(1, cloud.size() / 4'000'000);
  for (std::size_t i = 0; i < cloud.size(); i += stride) {
    const auto& p = cloud.points[i];
    if (std::abs(detail::height_above(slabs.ceiling_plane, p)) < 0.5 * slabs.epsilon) {
      xs.push_back(p.x());
      ys.push_back(p.y());
    }
  }
  const auto quantile = [](std::vector<float>& v, double q) {
    const auto k = static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return static_cast<double>(v[static_cast<std::size_t>(k)]);
  };
  Grid g;
  g.pixel = pixel;
  const double margin = 0.6;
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

}  // namespace

Result<BuildingModel> extract_structure(const PointCloud& cloud, const std::vector<Eigen::Vector3d>& stations,
                                        const StructureConfig& given) {
  BuildingModel model;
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

  // 0. What the cloud measures (noise, spacing), and the sizes that follow from it.
  const StructureScale scale = structure_scale(cloud, given);
  StructureConfig config = given;
  config.pixel_size = scale.pixel_m;
  config.wall_band_inside = scale.wall_band_inside_m;
  config.wall_band_outside = scale.wall_band_outside_m;
  config.column_max_fit_rms = scale.column_max_fit_rms_m;
  model.scale = scale.summary();
  model.point_spacing_p90 = scale.spacing_p90_m;
  spdlog::debug("structure: {}", model.scale);

  // 1. Floor and ceiling of the whole cloud, and the voxel size.
  auto global = detail::find_slabs(cloud, {}, config.voxel_size, nullptr, stations, config.self_return_radius_m, scale.noise_m, &model.notes);
  if (!global) return make_error(Errc::invalid_data, "structure: " + global.error().message);
  model.voxel_size = global->epsilon;
  model.noise_sigma = global->sigma;
  spdlog::debug("structure: floor z = {:.3f} m ({} points), ceiling z = {:.3f} m ({} points), noise {:.1f} mm, epsilon {:.1f} cm", global->floor_z,
                global->floor_points, global->ceiling_z, global->ceiling_points, 1e3 * global->sigma, 100.0 * global->epsilon);

  // 2. Rooms from the ceiling slab's top view.
  const Grid grid = grid_over_ceiling(cloud, *global, config.pixel_size);
  if (static_cast<double>(grid.cols) * grid.rows > 60e6) {
    return make_error(Errc::invalid_data, fmt("structure: the ceiling spans %.0f x %.0f m, too large for one storey", grid.cols * grid.pixel, grid.rows * grid.pixel));
  }
  std::vector<RoomRegion> regions = detail::segment_rooms(cloud, grid, *global, stations, config, scale, model.notes);
  if (regions.empty()) return make_error(Errc::invalid_data, "structure: no room found: no ceiling region holds a scan station");
  std::sort(regions.begin(), regions.end(), [](const auto& a, const auto& b) { return a.stations.front() < b.stations.front(); });

  std::vector<RoomWork> rooms(regions.size());
  cv::Mat room_label = cv::Mat::zeros(grid.rows, grid.cols, CV_16U);
  cv::Mat column_zone = cv::Mat::zeros(grid.rows, grid.cols, CV_16U);
  const int erode_px = static_cast<int>(std::lround(0.15 / grid.pixel));
  const cv::Mat erode_kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * erode_px + 1, 2 * erode_px + 1));
  for (std::size_t r = 0; r < regions.size(); ++r) {
    rooms[r].region = std::move(regions[r]);
    room_label.setTo(static_cast<int>(r + 1), rooms[r].region.mask);
    cv::Mat inner;
    cv::erode(rooms[r].region.mask, inner, erode_kernel);
    column_zone.setTo(static_cast<int>(r + 1), inner);
  }
  const auto room_of = [&](const Eigen::Vector3f& p) {
    int c = 0, r = 0;
    return grid.to_pixel(p.x(), p.y(), c, r) ? static_cast<int>(room_label.at<std::uint16_t>(r, c)) - 1 : -1;
  };

  // 3. Floor and ceiling per room (a strided subset is plenty for two planes).
  {
    std::vector<std::size_t> counts(rooms.size(), 0);
    for (const auto& p : cloud.points) {
      const int r = room_of(p);
      if (r >= 0) ++counts[static_cast<std::size_t>(r)];
    }
    std::vector<std::vector<std::size_t>> subsets(rooms.size());
    std::vector<std::size_t> seen(rooms.size(), 0);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const int r = room_of(cloud.points[i]);
      if (r < 0) continue;
      const auto ri = static_cast<std::size_t>(r);
      const std::size_t stride = std::max<std::size_t>(1, counts[ri] / 2'000'000);
      if (seen[ri]++ % stride == 0) subsets[ri].push_back(i);
    }
    std::vector<Result<Slabs>> found(rooms.size(), Result<Slabs>(make_error(Errc::invalid_data, "not searched")));
    parallel_for_each_index(rooms.size(), config.threads, [&](std::size_t r) {
      found[r] = detail::find_slabs(cloud, subsets[r], global->epsilon, &*global, {}, 0.0, scale.noise_m);
    });
    for (std::size_t r = 0; r < rooms.size(); ++r) {
      if (found[r]) {
        rooms[r].slabs = found[r].value();
      } else {
        rooms[r].slabs = *global;
        model.notes.push_back("room-" + std::to_string(r + 1) + ": " + found[r].error().message + "; using the storey's floor and ceiling");
      }
    }
  }

  // 4. Wall hypotheses from the top view, and a label image of their point bands.
  std::vector<const WallCandidate*> all_candidates;
  std::vector<int> candidate_room;
  for (std::size_t r = 0; r < rooms.size(); ++r) {
    rooms[r].candidates = detail::hough_wall_candidates(rooms[r].region, grid, config);
    for (const auto& c : rooms[r].candidates) {
      spdlog::debug("room-{} wall line: ({:.3f}, {:.3f}) dir ({:.3f}, {:.3f}) u {:.2f}..{:.2f}", r + 1, c.point.x(), c.point.y(),
                    c.direction.x(), c.direction.y(), c.u0, c.u1);
    }
    if (rooms[r].candidates.size() < 3) {
      model.notes.push_back("room-" + std::to_string(r + 1) + ": its boundary yields only " + std::to_string(rooms[r].candidates.size()) +
                            " wall lines; no walls modelled");
      rooms[r].candidates.clear();
    }
  }
  for (std::size_t r = 0; r < rooms.size(); ++r) {
    for (const auto& c : rooms[r].candidates) {
      rooms[r].wall_index.push_back(static_cast<int>(all_candidates.size()));
      all_candidates.push_back(&c);
      candidate_room.push_back(static_cast<int>(r));
    }
  }
  cv::Mat band_label(grid.rows, grid.cols, CV_32S, cv::Scalar(0));
  cv::Mat band_distance(grid.rows, grid.cols, CV_32F, cv::Scalar(1e9));
  for (std::size_t g = 0; g < all_candidates.size(); ++g) {
    const WallCandidate& w = *all_candidates[g];
    const double u0 = w.u0 - 0.3, u1 = w.u1 + 0.3;
    Eigen::AlignedBox2d box;
    for (const double u : {u0, u1}) {
      for (const double t : {-config.wall_band_outside, config.wall_band_inside}) box.extend(w.point + u * w.direction + t * w.inward);
    }
    int c0 = 0, r0 = 0, c1 = 0, r1 = 0;
    grid.to_pixel(box.min().x(), box.min().y(), c0, r0);
    grid.to_pixel(box.max().x(), box.max().y(), c1, r1);
    for (int r = std::max(0, r0); r <= std::min(grid.rows - 1, r1); ++r) {
      for (int c = std::max(0, c0); c <= std::min(grid.cols - 1, c1); ++c) {
        const Eigen::Vector2d q = grid.centre(c, r) - w.point;
        const double u = q.dot(w.direction), t = q.dot(w.inward);
        if (u < u0 || u > u1 || t < -config.wall_band_outside || t > config.wall_band_inside) continue;
        const auto d = static_cast<float>(std::abs(t));
        if (d < band_distance.at<float>(r, c)) {
          band_distance.at<float>(r, c) = d;
          band_label.at<int>(r, c) = static_cast<int>(g + 1);
        }
      }
    }
  }

  // 5. One pass: each point to its wall band, or to its room's top slice (column search).
  std::vector<std::vector<std::size_t>> bands(all_candidates.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.points[i];
    int c = 0, r = 0;
    if (!grid.to_pixel(p.x(), p.y(), c, r)) continue;
    const int g = band_label.at<int>(r, c) - 1;
    if (g >= 0) {
      bands[static_cast<std::size_t>(g)].push_back(i);
      continue;
    }
    const int room = static_cast<int>(column_zone.at<std::uint16_t>(r, c)) - 1;
    if (room < 0) continue;
    const double below_ceiling = detail::height_above(rooms[static_cast<std::size_t>(room)].slabs.ceiling_plane, p);
    if (below_ceiling > 0.05 && below_ceiling < 0.35) rooms[static_cast<std::size_t>(room)].slice.push_back(i);
  }

  // 6. Walls: fit (every wall of every room at once, on the threads given), order, corners, extents.
  std::vector<std::vector<WallFit>> room_fits(rooms.size());
  std::vector<std::pair<std::size_t, std::size_t>> wall_jobs;
  for (std::size_t r = 0; r < rooms.size(); ++r) {
    room_fits[r].resize(rooms[r].candidates.size());
    for (std::size_t k = 0; k < rooms[r].candidates.size(); ++k) wall_jobs.emplace_back(r, k);
  }
  parallel_for_each_index(wall_jobs.size(), config.threads, [&](std::size_t j) {
    const auto [r, k] = wall_jobs[j];
    const RoomWork& work = rooms[r];
    const WallCandidate& c = work.candidates[k];
    const double zf = z_on(work.slabs.floor_plane, c.point), zc = z_on(work.slabs.ceiling_plane, c.point);
    room_fits[r][k] = detail::fit_wall(cloud, bands[static_cast<std::size_t>(work.wall_index[k])], c, zf, zc, c.u1 - c.u0, config,
                                       scale, derive_seed(config.seed, r, k));
  });
  for (std::size_t r = 0; r < rooms.size(); ++r) {
    RoomWork& work = rooms[r];
    Room room;
    room.id = "room-" + std::to_string(r + 1);
    room.stations = work.region.stations;
    room.floor_plane = work.slabs.floor_plane;
    room.ceiling_plane = work.slabs.ceiling_plane;
    std::vector<WallFit> fits = std::move(room_fits[r]);
    // A step the top view put between two parallel walls that no wall surface backs was the
    // raster's raggedness: it goes, and so does the shorter of the two, the longer one's wall.
    for (std::size_t k = 0; k < work.candidates.size() && work.candidates.size() > 3;) {
      if (!work.candidates[k].step || fits[k].ok) {
        ++k;
        continue;
      }
      const std::size_t m = work.candidates.size();
      const std::size_t before = (k + m - 1) % m, after = (k + 1) % m;
      const double len_before = work.candidates[before].u1 - work.candidates[before].u0;
      const double len_after = work.candidates[after].u1 - work.candidates[after].u0;
      const std::size_t shorter = len_before < len_after ? before : after;
      std::vector<std::size_t> gone = {k, shorter};
      std::sort(gone.rbegin(), gone.rend());
      for (std::size_t g : gone) {
        work.candidates.erase(work.candidates.begin() + static_cast<std::ptrdiff_t>(g));
        work.wall_index.erase(work.wall_index.begin() + static_cast<std::ptrdiff_t>(g));
        fits.erase(fits.begin() + static_cast<std::ptrdiff_t>(g));
      }
      k = 0;
    }
    const auto plane_of = [&](std::size_t k) {
      const WallCandidate& c = work.candidates[k];
      Eigen::Vector4d plane;
      if (fits[k].ok) plane = fits[k].plane;
      else plane << c.inward.x(), c.inward.y(), 0.0, -c.inward.dot(c.point);
      return plane;
    };
    // A candidate's top-view midpoint moved onto its fitted plane (the top view's raster is
    // coarser than the plane).
    const auto on_plane = [&](std::size_t k) -> Eigen::Vector2d {
      const Eigen::Vector4d p = plane_of(k);
      const Eigen::Vector2d n = p.head<2>();
      const double norm = n.norm();
      const Eigen::Vector2d q = work.candidates[k].point;
      return q - (n.dot(q) + p.w()) / (norm * norm) * n;
    };
    // A line no wall surface backs (no planar patch, no point on its plane) is the raster's
    // raggedness at a corner or a door when its neighbours close the outline without it:
    // they meet near it, or they are one line (merged below). Otherwise it stays, said so.
    for (std::size_t k = 0; k < work.candidates.size() && work.candidates.size() > 3;) {
      if (fits[k].ok) {
        ++k;
        continue;
      }
      const std::size_t m = work.candidates.size();
      const std::size_t before = (k + m - 1) % m, after = (k + 1) % m;
      const WallCandidate& c = work.candidates[k];
      const Eigen::Vector4d a = plane_of(before), b = plane_of(after);
      const Eigen::Vector2d na = a.head<2>().normalized(), nb = b.head<2>().normalized();
      const double offset = std::abs(na.dot(on_plane(after)) + a.w() / a.head<2>().norm());
      const bool one_line = na.dot(nb) > std::cos(5.0 * M_PI / 180.0) && offset < std::max(3.0 * grid.pixel, 4.0 * scale.noise_m);
      Eigen::Vector2d corner;
      const double z_mid = 0.5 * (z_on(work.slabs.floor_plane, c.point) + z_on(work.slabs.ceiling_plane, c.point));
      const bool crossing = intersect(line_at(a, z_mid), line_at(b, z_mid), corner);
      const bool meet_near = std::abs(na.dot(nb)) < std::cos(3.0 * M_PI / 180.0) && crossing &&
                             (corner - c.point).norm() < 0.5 * (c.u1 - c.u0) + std::max(0.5, 0.1 * (c.u1 - c.u0));
      spdlog::debug("structure: unbacked line {} ({:.2f} m): neighbours' normals dot {:.5f}, offset {:.3f} m, corner {:.2f} m away", k, c.u1 - c.u0,
                    na.dot(nb), offset, crossing ? (corner - c.point).norm() : -1.0);
      if (!one_line && !meet_near) {
        ++k;
        continue;
      }
      model.notes.push_back(room.id + ": a top-view line of " + fmt("%.2f m", c.u1 - c.u0) + " that no wall surface backs (" + fits[k].why +
                            ") is dropped; its neighbours " + (one_line ? "are one wall" : "meet at a corner"));
      work.candidates.erase(work.candidates.begin() + static_cast<std::ptrdiff_t>(k));
      work.wall_index.erase(work.wall_index.begin() + static_cast<std::ptrdiff_t>(k));
      fits.erase(fits.begin() + static_cast<std::ptrdiff_t>(k));
      k = 0;
    }
    // Consecutive lines whose planes came out as one (a spur of the top view whose band held
    // the neighbour's wall): the shorter goes, so that every corner is a real intersection.
    for (std::size_t k = 0; k < work.candidates.size() && work.candidates.size() > 3;) {
      const std::size_t m = work.candidates.size(), next = (k + 1) % m;
      const Eigen::Vector4d a = plane_of(k), b = plane_of(next);
      const Eigen::Vector2d na = a.head<2>().normalized(), nb = b.head<2>().normalized();
      const Eigen::Vector2d mid_b = on_plane(next);
      const double offset = std::abs(na.dot(mid_b) + a.w() / a.head<2>().norm());
      if (na.dot(nb) > std::cos(5.0 * M_PI / 180.0) && offset < std::max(3.0 * grid.pixel, 4.0 * scale.noise_m)) {
        const std::size_t gone = work.candidates[k].u1 - work.candidates[k].u0 < work.candidates[next].u1 - work.candidates[next].u0 ? k : next;
        work.candidates.erase(work.candidates.begin() + static_cast<std::ptrdiff_t>(gone));
        work.wall_index.erase(work.wall_index.begin() + static_cast<std::ptrdiff_t>(gone));
        fits.erase(fits.begin() + static_cast<std::ptrdiff_t>(gone));
        k = 0;
        continue;
      }
      ++k;
    }
    const std::size_t n = work.candidates.size();
    std::vector<Eigen::Vector4d> planes(n);
    for (std::size_t k = 0; k < n; ++k) {
      const WallCandidate& c = work.candidates[k];
      planes[k] = plane_of(k);
      if (!fits[k].ok) {
        model.notes.push_back(room.id + ": wall line " + std::to_string(k) + " (" + fmt("%.2f m", c.u1 - c.u0) +
                              ") has no fitted plane: " + fits[k].why + "; kept at its top-view position");
      }
    }
    // Corners: consecutive walls intersected at mid height.
    std::vector<Eigen::Vector2d> corners(n);  // corner k joins wall k and wall k+1
    bool closed = n >= 3;
    for (std::size_t k = 0; k < n && closed; ++k) {
      const std::size_t next = (k + 1) % n;
      const Eigen::Vector2d mid = 0.5 * (work.candidates[k].point + work.candidates[next].point);
      const double z_mid = 0.5 * (z_on(work.slabs.floor_plane, mid) + z_on(work.slabs.ceiling_plane, mid));
      if (!intersect(line_at(planes[k], z_mid), line_at(planes[next], z_mid), corners[k])) {
        model.notes.push_back(room.id + ": walls " + std::to_string(k) + " and " + std::to_string(next) +
                              " are parallel where they meet; the room's outline is left open");
        closed = false;
      }
    }
    if (closed) {
      // Name walls from the corner with the lowest y (then x), counter-clockwise.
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
        w.plane = planes[k];
        w.start = corners[(k + n - 1) % n];
        w.end = corners[k];
        w.width = (w.end - w.start).norm();
        const Eigen::Vector2d mid = 0.5 * (w.start + w.end);
        w.height = z_on(work.slabs.ceiling_plane, mid) - z_on(work.slabs.floor_plane, mid);
        w.inliers = fits[k].inliers;
        w.delta = fits[k].delta;
        w.rms = fits[k].rms;
        w.previous = room.id + "/w" + std::to_string((j + n - 1) % n);
        w.next = room.id + "/w" + std::to_string((j + 1) % n);
        room.walls.push_back(static_cast<int>(model.walls.size()));
        room.outline.push_back(w.start);
        model.walls.push_back(w);
      }
    }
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
    model.rooms.push_back(room);
  }

  // 7. Volumetric walls: faces of two rooms, anti-parallel and a wall's thickness apart.
  for (std::size_t a = 0; a < model.walls.size(); ++a) {
    for (std::size_t b = a + 1; b < model.walls.size(); ++b) {
      const Wall& wa = model.walls[a];
      const Wall& wb = model.walls[b];
      if (wa.room == wb.room) continue;
      const Eigen::Vector2d na = wa.plane.head<2>().normalized(), nb = wb.plane.head<2>().normalized();
      if (na.dot(nb) > -std::cos(3.0 * M_PI / 180.0)) continue;
      const Eigen::Vector2d mb = 0.5 * (wb.start + wb.end), ma = 0.5 * (wa.start + wa.end);
      const double behind_a = -(na.dot(mb) + wa.plane.w() / wa.plane.head<2>().norm());
      const double behind_b = -(nb.dot(ma) + wb.plane.w() / wb.plane.head<2>().norm());
      const double thickness = 0.5 * (behind_a + behind_b);
      if (thickness < 0.03 || thickness > config.max_wall_thickness) continue;
      const Eigen::Vector2d dir = (wa.end - wa.start).normalized();
      const double s0 = (wb.start - wa.start).dot(dir), s1 = (wb.end - wa.start).dot(dir);
      const double overlap = std::min(wa.width, std::max(s0, s1)) - std::max(0.0, std::min(s0, s1));
      if (overlap < 0.2) continue;
      model.volumetric_walls.push_back({"vw" + std::to_string(model.volumetric_walls.size() + 1), wa.id, wb.id, thickness, overlap});
    }
  }

  // 8. Columns: candidates from each room's top slice, kept when they stand the full height.
  struct Candidate {
    detail::ColumnCandidate shape;
    std::size_t room;
    std::array<std::size_t, 4> band_points{0, 0, 0, 0};
  };
  std::vector<Candidate> candidates;
  for (std::size_t r = 0; r < rooms.size(); ++r) {
    for (const auto& c : detail::find_column_candidates(cloud, rooms[r].slice, grid, rooms[r].region.mask, config)) {
      candidates.push_back({c, r, {}});
    }
  }
  if (!candidates.empty()) {
    for (const auto& p : cloud.points) {
      for (auto& c : candidates) {
        const double reach = (c.shape.shape == Column::Shape::circle ? c.shape.radius : 0.5 * c.shape.size.norm()) + 0.05;
        if (std::abs(p.x() - c.shape.center.x()) > reach || std::abs(p.y() - c.shape.center.y()) > reach) continue;
        if (detail::distance_to_column(c.shape, p.head<2>().cast<double>()) > 0.02) continue;
        const Slabs& s = rooms[c.room].slabs;
        const double h = detail::height_above(s.floor_plane, p), H = s.ceiling_z - s.floor_z;
        const int band = static_cast<int>(std::floor(4.0 * (h - 0.1) / (H - 0.5)));
        if (band >= 0 && band < 4) ++c.band_points[static_cast<std::size_t>(band)];
      }
    }
  }
  for (const auto& c : candidates) {
    const auto bands_seen = std::count_if(c.band_points.begin(), c.band_points.end(), [](std::size_t k) { return k >= 20; });
    if (bands_seen < 3) {
      model.notes.push_back(fmt("a column-like section at (%.2f, %.2f) does not reach the floor; not a free column", c.shape.center.x(), c.shape.center.y()));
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

  // 9. B-Rep per room.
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
  return model;
}

}  // namespace tlsbim::proc

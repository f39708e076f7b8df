#include "tlsbim/registration/scan_conditioning.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/registration/mixed_pixels.hpp"

namespace tlsbim::reg {
namespace {

std::string format(const char* fmt, double a, double b = 0.0, double c = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c);
  return buf;
}

// A plane's normal (towards +up) through the patches' centroids, weighted by their points.
std::optional<Eigen::Vector3d> plane_normal(const std::vector<const SurfacePatch*>& patches, const Eigen::Vector3d& up) {
  if (patches.size() < 3) return std::nullopt;
  double w = 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto* p : patches) {
    mean += p->points * p->centroid.cast<double>();
    w += p->points;
  }
  mean /= w;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto* p : patches) {
    const Eigen::Vector3d d = p->centroid.cast<double>() - mean;
    cov += p->points * d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  // Spread in two directions (not a row of patches along one line, which leaves it free to roll).
  if (!(eig.eigenvalues()(1) > 0.05 * eig.eigenvalues()(2))) return std::nullopt;
  Eigen::Vector3d n = eig.eigenvectors().col(0);
  if (n.dot(up) < 0.0) n = -n;
  return n;
}

}  // namespace

const char* to_string(LevelSource source) {
  switch (source) {
    case LevelSource::inclinometer: return "inclinometer";
    case LevelSource::floor_and_ceiling: return "floor and ceiling";
    case LevelSource::none: break;
  }
  return "none";
}

std::optional<Eigen::Vector3d> up_from_horizontal_surfaces(const std::vector<SurfacePatch>& patches, double max_tilt_deg) {
  // Patches whose normal is within a wide cone of the scan's z axis, oriented up: wide, so a
  // head tilted beyond max_tilt_deg is measured (and refused with its angle) rather than left
  // unlevelled. The start is the normal with the most points within 2 deg of it (the floor
  // and ceiling, not a ramp or a sloped ceiling beside them); then the weighted mean of those
  // within 2 deg of the estimate, twice.
  const double cos_wide = std::cos(deg_to_rad(std::max(max_tilt_deg + 3.0, 30.0)));
  const double cos_near = std::cos(deg_to_rad(2.0));
  std::vector<const SurfacePatch*> horizontal;
  for (const auto& p : patches) {
    if (std::abs(p.normal.z()) >= cos_wide) horizontal.push_back(&p);
  }
  if (horizontal.size() < 6) return std::nullopt;
  const auto up_normal = [](const SurfacePatch* p) { return (p->normal.z() < 0 ? -p->normal : p->normal).cast<double>().eval(); };
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  double best_support = -1.0;
  const std::size_t stride = std::max<std::size_t>(1, horizontal.size() / 400);
  for (std::size_t i = 0; i < horizontal.size(); i += stride) {
    const Eigen::Vector3d candidate = up_normal(horizontal[i]);
    double support = 0.0;
    for (const auto* q : horizontal) support += up_normal(q).dot(candidate) >= cos_near ? q->points : 0.0;
    if (support > best_support) {
      best_support = support;
      up = candidate;
    }
  }
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector3d next = Eigen::Vector3d::Zero();
    for (const auto* p : horizontal) {
      const Eigen::Vector3d n = up_normal(p);
      if (n.dot(up) >= cos_near) next += p->points * n;
    }
    if (next.norm() <= 0.0) break;
    up = next.normalized();
  }
  // Floor (the most points below the head) and ceiling (above) as planes through their patches.
  std::vector<std::pair<double, const SurfacePatch*>> heights;
  for (const auto* p : horizontal) {
    const Eigen::Vector3d n = (p->normal.z() < 0 ? -p->normal : p->normal).cast<double>();
    if (n.dot(up) >= std::cos(deg_to_rad(2.0))) heights.emplace_back(up.dot(p->centroid.cast<double>()), p);
  }
  const auto layer = [&](bool below) {
    // The height with the most points within +-5 cm, on one side of the head.
    std::vector<const SurfacePatch*> best;
    double best_points = 0.0;
    for (const auto& [h, p] : heights) {
      if (below ? h > -0.3 : h < 0.2) continue;
      std::vector<const SurfacePatch*> members;
      double points = 0.0;
      for (const auto& [h2, q] : heights) {
        if (std::abs(h2 - h) < 0.05) {
          members.push_back(q);
          points += q->points;
        }
      }
      if (points > best_points) {
        best_points = points;
        best = members;
      }
    }
    return std::make_pair(plane_normal(best, up), best_points);
  };
  const auto [floor_n, floor_points] = layer(true);
  const auto [ceiling_n, ceiling_points] = layer(false);
  Eigen::Vector3d refined = Eigen::Vector3d::Zero();
  if (floor_n) refined += floor_points * *floor_n;
  if (ceiling_n) refined += ceiling_points * *ceiling_n;
  if (refined.norm() > 0.0) up = refined.normalized();
  return up;
}

Result<ConditionedScan> condition_scan(const PointCloud& cloud_scan, const std::optional<Inclination>& reading,
                                       const ConditioningConfig& config, const std::string& name) {
  ConditionedScan out;
  out.input_points = cloud_scan.size();
  const bool has_intensity = cloud_scan.intensity.size() == cloud_scan.size();
  const double min_r2 = config.min_range_m * config.min_range_m;
  // Finite points in the scanner's order (mixed pixels are judged against their grid
  // neighbours, near ones included), and which of them lie beyond the minimum range.
  std::vector<Eigen::Vector3f> finite;
  std::vector<std::size_t> source;
  finite.reserve(cloud_scan.size());
  source.reserve(cloud_scan.size());
  std::vector<Eigen::Vector3f> far_points;
  far_points.reserve(cloud_scan.size());
  for (std::size_t i = 0; i < cloud_scan.size(); ++i) {
    const Eigen::Vector3f& p = cloud_scan.points[i];
    if (!p.allFinite()) {
      ++out.non_finite;
      continue;
    }
    finite.push_back(p);
    source.push_back(i);
    if (static_cast<double>(p.squaredNorm()) < min_r2) ++out.near_range;
    else far_points.push_back(p);
  }
  std::vector<SurfacePatch> patches;
  SurfaceStatistics measured = measure_surfaces(far_points, Eigen::Vector3f::Zero(), config.statistics, &patches);
  far_points = {};
  MixedPixels mixed;
  if (config.filter_mixed_pixels) {
    mixed = find_mixed_pixels(finite, measured, config.mixed_pixels);
    out.mixed_pixels = mixed.count;
    if (!mixed.organised && !mixed.note.empty()) out.notes.push_back(mixed.note);
  }
  PointCloud usable;
  usable.reserve(finite.size());
  for (std::size_t k = 0; k < finite.size(); ++k) {
    const Eigen::Vector3f& p = finite[k];
    if (static_cast<double>(p.squaredNorm()) < min_r2) continue;
    if (!mixed.mixed.empty() && mixed.mixed[k] != 0) {
      out.mixed_level.push_back(p);
      continue;
    }
    usable.push_back(p, has_intensity ? cloud_scan.intensity[source[k]] : 0.0f);
  }
  finite = {};
  if (out.non_finite > 0) {
    out.notes.push_back(std::to_string(out.non_finite) + " of " + std::to_string(out.input_points) + " points are NaN or infinite (dropped)");
  }
  if (usable.size() < config.min_points) {
    std::string why;
    if (out.input_points == 0) {
      why = "the scan is empty";
    } else if (out.near_range > 0 && out.near_range + out.non_finite == out.input_points) {
      why = "all " + std::to_string(out.near_range) + " finite points lie within the " + format("%.2f", config.min_range_m) +
            " m minimum range (the station's own mount and platform); nothing of the site is left";
    } else {
      why = "only " + std::to_string(usable.size()) + " usable points of " + std::to_string(out.input_points) + " (" +
            std::to_string(out.non_finite) + " not finite, " + std::to_string(out.near_range) + " within the " +
            format("%.2f", config.min_range_m) + " m minimum range); at least " + std::to_string(config.min_points) + " are needed";
    }
    return make_error(Errc::invalid_data, name + ": " + why);
  }
  std::vector<double> ranges;
  for (std::size_t i = 0; i < usable.size(); i += std::max<std::size_t>(1, usable.size() / 5000)) ranges.push_back(usable.points[i].norm());
  std::nth_element(ranges.begin(), ranges.begin() + static_cast<std::ptrdiff_t>(ranges.size() / 2), ranges.end());
  const double median_range = ranges[ranges.size() / 2];
  if (median_range > config.max_median_range_m) {
    return make_error(Errc::invalid_data, name + ": the points' median range is " + format("%.0f", median_range) +
                                              " m: the coordinates are not in metres (millimetres would give 1000 times the size; tlsbim import --units mm reads such files)");
  }

  const std::optional<Eigen::Vector3d> up_surfaces = up_from_horizontal_surfaces(patches, config.max_tilt_deg);
  const auto tilt_of_up = [](const Eigen::Vector3d& up) { return rad_to_deg(std::acos(std::clamp(up.normalized().z(), -1.0, 1.0))); };
  if (!config.level) {
    out.notes.push_back("levelling is off: kept as measured");
  } else if (reading) {
    out.level_source = LevelSource::inclinometer;
    out.R_level_scan = leveling_rotation(*reading);
    out.tilt_deg = rad_to_deg(tilt_angle(*reading));
    if (up_surfaces) {
      const Eigen::Vector3d up_reading = out.R_level_scan.transpose() * Eigen::Vector3d::UnitZ();
      out.level_disagreement_deg = rad_to_deg(std::acos(std::clamp(up_reading.dot(*up_surfaces), -1.0, 1.0)));
      if (*out.level_disagreement_deg > config.max_level_disagreement_deg) {
        out.notes.push_back(format("the compensator and the floor and ceiling disagree by %.2f deg (a sloped floor?); the compensator is used",
                                   *out.level_disagreement_deg));
      }
    }
  } else if (up_surfaces) {
    out.level_source = LevelSource::floor_and_ceiling;
    out.R_level_scan = leveling_rotation(inclination_from_up(*up_surfaces));
    out.tilt_deg = tilt_of_up(*up_surfaces);
  } else {
    out.notes.push_back("not levelled: no compensator reading and no horizontal surface within " + format("%.0f", config.max_tilt_deg) +
                        " deg of the scanner's axis; kept as measured");
  }
  if (out.tilt_deg > config.max_tilt_deg) {
    return make_error(Errc::invalid_data, name + ": the scanner is tilted " + format("%.2f", out.tilt_deg) + " deg from level (" +
                                              to_string(out.level_source) + "); at most " + format("%.1f", config.max_tilt_deg) +
                                              " deg is levelled: re-level the head and scan again");
  }
  if (out.level_source == LevelSource::none && !patches.empty()) {
    // Without any horizontal surface the scan might still be steeply tilted: say so.
    int steep = 0;
    for (const auto& p : patches) steep += std::abs(p.normal.z()) > std::cos(deg_to_rad(20.0)) ? 1 : 0;
    if (steep > 10) out.notes.push_back("horizontal-looking surfaces more than 5 deg off the scanner's axis: the scan may be tilted beyond levelling");
  }
  const Eigen::Matrix3f R = out.R_level_scan.cast<float>();
  for (auto& p : usable.points) p = R * p;
  for (auto& p : out.mixed_level) p = R * p;
  out.cloud_level = std::move(usable);
  // The statistics hold in the levelled frame too (a rotation about the viewpoint).
  out.statistics = measured;
  return out;
}

}  // namespace tlsbim::reg

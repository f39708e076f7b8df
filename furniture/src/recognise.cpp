#include "tlsbim/furniture/recognise.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <chrono>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "tlsbim/common/log.hpp"
#include "tlsbim/common/parallel.hpp"
#include "room_cloud.hpp"
#include "surface_fit.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/furniture/leg_patterns.hpp"
#include "tlsbim/registration/kdtree.hpp"

namespace tlsbim::furn {
namespace {

using namespace detail;

// The best few starts of a place, after their coarse alignment, are refined fully.
constexpr std::size_t kStartsRefined = 3;
// Regions of a model's size fitted, closest in size first; a fit is an item when its visible
// surface lies this close to the cloud on average, with this share within fit_inlier_m.
constexpr std::size_t kMaxRegionsFitted = 6;
constexpr double kSizeShare = 0.20;
constexpr double kMaxFitDistance = 0.015;  // or 4 sigma of the range noise or half the spacing, when larger
constexpr double kMinFitShare = 70.0;
constexpr std::size_t kFitsScored = 4;  // places whose best fit is scored again on what the stations saw,
constexpr double kScoredMargin = 1.1;    // when within 10 % (and 2.5 mm) of the best facing-surface d

// The yaws the model's shape cannot tell apart: 2 for a rectangle, 4 for a square footprint.
std::vector<double> symmetric_starts(const fmdb::ModelRecord& m, double yaw) {
  const auto& g = m.geometry;
  // A chair's leg pattern repeats n times around (n legs): n starts. A star's partial view
  // correlates nearly as well half a period off (its arms where the gaps were, the seat and
  // back unchanged), so a star gets 2n starts, 360/(2n) degrees apart.
  if (m.cls == "chair") {
    const bool star = g.pattern == "continuous";
    const int n = std::max(1, star ? 2 * g.arms : g.legs);
    std::vector<double> starts;
    for (int k = 0; k < n; ++k) starts.push_back(yaw + 2.0 * M_PI * k / n);
    return starts;
  }
  if (m.cls == "basket" && g.section == "circle") return {0.0};
  const bool square = std::abs(g.length - g.width) < 0.05;
  if (square) return {yaw, yaw + M_PI_2, yaw + M_PI, yaw - M_PI_2};
  return {yaw, yaw + M_PI};
}

// The footprint (length along the model's x, width along y) and the slice its recogniser looks at.
struct Signature {
  double length = 0.0, width = 0.0;
  double z0 = 0.0, z1 = 0.0;
  bool partial = false;  // the slice may show only the faces seen (wardrobes' sides)
};

Signature signature_of(const fmdb::ModelRecord& m) {
  const auto& g = m.geometry;
  Signature s;
  if (m.cls == "table") {
    s = {g.length, g.width, g.height - g.thickness - 0.015, g.height + 0.015, false};
  } else if (m.cls == "chair") {
    s = {g.seat_length, g.seat_width, g.seat_height - 0.05, g.seat_height + 0.015, false};
  } else if (m.cls == "wardrobe") {
    s = {g.length, g.width, g.height - 0.25, g.height - 0.02, true};
  } else {  // basket
    const double d = g.section == "circle" ? 2.0 * g.radius : 0.0;
    s = {g.section == "circle" ? d : g.length, g.section == "circle" ? d : g.width, 0.5 * g.height, g.height - 0.01, true};
  }
  return s;
}

// Where to fit a model, and from which poses: a recogniser's answer.
struct Proposal {
  V2 centre{0, 0};
  std::vector<std::pair<V2, double>> starts;  // (centre, yaw) for ICP
  double err = 0.0;                           // the recogniser's criterion
  std::string how;
};


// Tables, wardrobes, baskets: regions of the model's slice whose two main lengths are the
// model's (a partial view: no longer than it, its longer side seen), closest first.
std::vector<Proposal> region_proposals(const RoomCloud& rc, const fmdb::ModelRecord& model, const Signature& sig, double pixel, int close,
                                       double size_tolerance) {
  std::vector<Proposal> out;
  std::vector<Region> regions = slice_regions(rc, sig.z0, sig.z1, pixel, close);
  const std::size_t sliced = regions.size();
  for (std::size_t at = 0; at < sliced && sig.partial; ++at) {  // seen by their vertical faces (a table by its top)
    if (regions[at].length <= sig.length + size_tolerance && regions[at].width <= sig.width + size_tolerance) continue;
    if (auto part = stacked_part(rc, regions[at], pixel)) regions.push_back(std::move(*part));
  }
  for (std::size_t at = 0; at < regions.size(); ++at) {
    const Region& found = regions[at];
    // Its scatter axes; and for a box that may stand in a corner (a wardrobe, a basket), the
    // nearest wall's axes: two faces seen in a corner make an L whose scatter axis is its diagonal.
    std::vector<Region> frames = {found};
    if (sig.partial) {
      double nearest = 1e9;
      V2 wall_dir(1, 0);
      for (const auto& w : rc.walls) {
        const double gap = std::abs(w.head<2>().dot(found.centre) + w.w());
        if (gap < nearest) nearest = gap, wall_dir = V2(-w.y(), w.x());
      }
      if (nearest < 1e8) frames.push_back(along(rc, found, wall_dir));
    }
    // Identical items side by side (twin tables a few centimetres apart) close into one region
    // whose length or width is a multiple of the model's: one region per item along that axis.
    if (!sig.partial) {
      const V2 minor(-found.major.y(), found.major.x());
      for (int k = 2; k <= 3; ++k) {
        for (const bool stacked_on_major : {true, false}) {      // the region's axis the items line up on
          for (const bool stacked_by_width : {true, false}) {    // the model's side that repeats
            const double l = stacked_on_major ? found.length : found.width, w = stacked_on_major ? found.width : found.length;
            const double unit = stacked_by_width ? sig.width : sig.length, other = stacked_by_width ? sig.length : sig.width;
            if (std::abs(l - k * unit) > size_tolerance || std::abs(w - other) > size_tolerance) continue;
            const V2 axis = stacked_on_major ? found.major : minor;
            for (int i = 0; i < k; ++i) {
              Region part = found;
              part.centre = found.centre + (i - 0.5 * (k - 1)) * (l / k) * axis;
              // The part's major axis is along the model's length.
              part.major = stacked_by_width ? V2(-axis.y(), axis.x()) : axis;
              part.length = stacked_by_width ? w : l / k;
              part.width = stacked_by_width ? l / k : w;
              frames.push_back(part);
            }
          }
        }
      }
    }
    for (const Region& r : frames) {
      double err = std::abs(r.length - sig.length) + std::abs(r.width - sig.width);
      bool fits = std::abs(r.length - sig.length) <= size_tolerance && std::abs(r.width - sig.width) <= size_tolerance;
      if (!fits && sig.partial) {
        fits = r.length <= sig.length + size_tolerance && r.width <= sig.width + size_tolerance && r.length >= sig.length - size_tolerance;
        err = std::abs(r.length - sig.length) + 0.5 * size_tolerance;
      }
      if (!fits) continue;
      Proposal p;
      p.centre = r.centre;
      p.err = err;
      p.how = model.cls + " from slice " + std::to_string(static_cast<int>(100 * sig.z0)) + ".." + std::to_string(static_cast<int>(100 * sig.z1)) + " cm" +
              (&r == &frames.front() ? "" : sig.partial ? ", along its wall" : ", one of identical items side by side") +
              (at < sliced ? "" : ", its pixels of one point left out");
      // The region's centre is the footprint's only when the whole of it was seen; a partial
      // view (a wardrobe's front) puts the box behind what was seen: both sides are tried.
      std::vector<V2> centres = {r.centre};
      if (sig.partial && r.width < sig.width) {
        const V2 minor(-r.major.y(), r.major.x());
        const double shift = 0.5 * (sig.width - r.width);
        centres.push_back(r.centre + shift * minor);
        centres.push_back(r.centre - shift * minor);
      }
      const double yaw0 = std::atan2(r.major.y(), r.major.x());
      for (const V2& centre : centres) {
        for (const double yaw : symmetric_starts(model, yaw0)) p.starts.emplace_back(centre, yaw);
      }
      out.push_back(std::move(p));  // both frames: the fit tells them apart
    }
  }
  if (out.empty()) {
    for (const Region& r : slice_regions(rc, sig.z0, sig.z1, pixel, close)) {
      spdlog::debug("  region {:.3f} x {:.3f} at ({:.2f}, {:.2f}), {} points; the model's {:.3f} x {:.3f} (tolerance {:.3f})", r.length, r.width,
                    r.centre.x(), r.centre.y(), r.points.size(), sig.length, sig.width, size_tolerance);
    }
  }
  std::sort(out.begin(), out.end(), [](const Proposal& a, const Proposal& b) { return a.err < b.err; });
  if (out.size() > kMaxRegionsFitted) out.resize(kMaxRegionsFitted);
  return out;
}

// The alive points of a room between two heights above its floor, as occupied 2 cm voxels.
struct VoxelSet {
  static constexpr double kVoxel = 0.02;
  std::unordered_set<std::int64_t> cells;
  static std::int64_t key(const V3& p) {
    const auto c = [](double v) { return static_cast<std::int64_t>(std::floor(v / kVoxel)) & 0x1FFFFF; };
    return (c(p.x()) << 42) | (c(p.y()) << 21) | c(p.z());
  }
  // The share of `points` (item frame, every one lifted to the floor at z_floor) with an
  // occupied voxel within one voxel of it.
  double support(const std::vector<V3>& points, const Eigen::Isometry3d& T_world_item, double z_floor) const {
    if (points.empty()) return 0.0;
    std::size_t hit = 0;
    for (const V3& p : points) {
      const V3 w = T_world_item * p + V3(0, 0, z_floor);
      bool found = false;
      for (int dx = -1; dx <= 1 && !found; ++dx) {
        for (int dy = -1; dy <= 1 && !found; ++dy) {
          for (int dz = -1; dz <= 1 && !found; ++dz) found = cells.count(key(w + kVoxel * V3(dx, dy, dz))) > 0;
        }
      }
      hit += found;
    }
    return static_cast<double>(hit) / static_cast<double>(points.size());
  }
};

VoxelSet occupancy(const RoomCloud& rc, double z0, double z1) {
  VoxelSet set;
  for (std::size_t i = 0; i < rc.points.size(); ++i) {
    if (rc.alive[i] && rc.up[i] >= z0 && rc.up[i] <= z1) set.cells.insert(VoxelSet::key(rc.points[i]));
  }
  return set;
}

// Up to 400 of the model's surface samples at or above `z` (item frame), facing up or sideways.
std::vector<V3> upper_body(const Samples& s, double z) {
  std::vector<V3> all;
  for (std::size_t i = 0; i < s.p.size(); ++i) {
    if (s.p[i].z() >= z && s.n[i].z() > -0.5) all.push_back(s.p[i]);
  }
  std::vector<V3> out;
  const std::size_t stride = std::max<std::size_t>(1, all.size() / 400);
  for (std::size_t k = 0; k < all.size(); k += stride) out.push_back(all[k]);
  return out;
}

// Chairs by their leg pattern (leg_patterns.hpp): the slice at the legs' height, below the seat.
// Discrete legs: the pairwise distances of the leg spots; a star: the cross-correlation of its
// image turned in 2 degree steps.
std::vector<Proposal> chair_proposals(const RoomCloud& rc, const fmdb::ModelRecord& model, const Samples& samples, double pixel,
                                      double model_spacing) {
  const auto& g = model.geometry;
  const bool star = g.pattern == "continuous";
  const double z0 = star ? 0.02 : 0.25 * g.seat_height, z1 = star ? 0.25 * g.seat_height : 0.6 * g.seat_height;
  std::vector<V2> model_slice, cloud_slice;
  for (const V3& p : samples.p) {
    if (p.z() >= z0 && p.z() <= z1) model_slice.push_back(p.head<2>());
  }
  for (std::size_t i = 0; i < rc.points.size(); ++i) {
    if (rc.alive[i] && rc.up[i] >= z0 && rc.up[i] <= z1) cloud_slice.push_back(rc.points[i].head<2>());
  }
  std::vector<Proposal> out;
  if (model_slice.empty() || cloud_slice.empty()) return out;
  const std::string slice = std::to_string(static_cast<int>(100 * z0)) + ".." + std::to_string(static_cast<int>(100 * z1)) + " cm";
  if (!star) {
    // The model's slice is clean: every blob in it smaller than a quarter metre is a leg.
    const std::vector<Spot> legs = find_spots(model_slice, pixel, 0.25);
    std::vector<V2> model_legs;
    double leg = g.leg;
    for (const Spot& s : legs) model_legs.push_back(s.centre);
    if (!(leg > 0.0)) {
      leg = 0.0;
      for (const Spot& s : legs) leg += s.extent / static_cast<double>(legs.size());
    }
    // A leg's spot: no larger than the leg and its mixed pixels, with a share of the points a
    // leg's face shows at the cloud's spacing (single stray points are no leg).
    const double spacing = std::max(model_spacing, 0.005);
    const auto min_points = static_cast<std::size_t>(std::max(3.0, 0.1 * (z1 - z0) * leg / (spacing * spacing)));
    std::vector<Spot> spots;
    for (const Spot& s : find_spots(cloud_slice, pixel, std::max(2.0 * leg, leg + 3.0 * pixel))) {
      spdlog::trace("  spot at ({:.3f}, {:.3f}): {} points, {:.3f} m", s.centre.x(), s.centre.y(), s.points, s.extent);
      if (s.points >= min_points) spots.push_back(s);
    }
    const int n = static_cast<int>(model_legs.size());
    const double tolerance = std::max(0.02, 2.0 * pixel);
    spdlog::debug("  legs: the model shows {} in slice {}, the room {} spots of a leg's size (at least {} points)", n, slice, spots.size(), min_points);
    // Two legs seen are enough to propose (a chair by a wall or a table shows its outer legs).
    // Two legs leave the chair on either side of them, and stray spots make pairs too: each
    // pose is ranked by the legs it matched and by the support of its upper body (seat and
    // back) in the cloud, the part a scanner above sees best; the fit decides among the best.
    const std::vector<V3> body = upper_body(samples, g.seat_height - 0.05);
    const VoxelSet occupied = occupancy(rc, g.seat_height - 0.1, std::max(g.back_height, g.seat_height) + 0.05);
    for (const PatternPose& pose : match_leg_pattern(model_legs, spots, tolerance, 2)) {
      Proposal p;
      p.centre = pose.centre;
      const double support = occupied.support(body, pose_xy_yaw(pose.centre, 0.0, pose.yaw), proc::z_on(rc.floor, pose.centre));
      p.err = (1.0 - support) + pose.score + 0.05 * (n - pose.matched);
      spdlog::trace("  leg pattern at ({:.2f}, {:.2f}) yaw {:.0f} deg: {} of {} legs, score {:.3f}, body support {:.2f}", pose.centre.x(),
                    pose.centre.y(), pose.yaw * 180.0 / M_PI, pose.matched, n, pose.score, support);
      p.how = "chair from its " + std::to_string(pose.matched) + " of " + std::to_string(n) + " leg spots in slice " + slice;
      for (const double yaw : symmetric_starts(model, pose.yaw)) p.starts.emplace_back(pose.centre, yaw);
      out.push_back(std::move(p));
    }
    std::sort(out.begin(), out.end(), [](const Proposal& a, const Proposal& b) { return a.err < b.err; });
    if (out.size() > kMaxRegionsFitted) out.resize(kMaxRegionsFitted);
    return out;
  }
  // A star: regions of the slice no wider than it, each searched by cross-correlation.
  const double span = 2.0 * std::max(g.arm_length, 0.1);
  const int close = std::max(1, static_cast<int>(std::round(0.03 / pixel)));
  for (const Region& r : slice_regions(rc, z0, z1, pixel, close)) {
    if (r.length > span + 0.1 || r.length < 0.3 * span) continue;
    std::vector<V2> near;
    for (const V2& q : cloud_slice) {
      if ((q - r.centre).norm() < span) near.push_back(q);
    }
    const PatternPose pose = match_star_pattern(model_slice, near, r.centre, 0.15, pixel, std::max(1, g.arms));
    Proposal p;
    p.centre = pose.centre;
    p.err = pose.score;
    p.how = "chair from its star (correlation " + std::to_string(1.0 - pose.score).substr(0, 4) + ") in slice " + slice;
    for (const double yaw : symmetric_starts(model, pose.yaw)) p.starts.emplace_back(pose.centre, yaw);
    out.push_back(std::move(p));
  }
  std::sort(out.begin(), out.end(), [](const Proposal& a, const Proposal& b) { return a.err < b.err; });
  if (out.size() > kMaxRegionsFitted) out.resize(kMaxRegionsFitted);
  return out;
}

// The paper's order: tables, chairs, wardrobe-like furniture, baskets.
int order_of(const std::string& cls) {
  return cls == "table" ? 0 : cls == "chair" ? 1 : cls == "wardrobe" ? 2 : 3;
}

}  // namespace

double shape_yaw_period(const fmdb::ModelRecord& m) {
  const auto& g = m.geometry;
  if (m.cls == "basket" && g.section == "circle") return 0.0;
  if (m.cls == "table" || m.cls == "basket") return std::abs(g.length - g.width) < 1e-3 ? M_PI_2 : M_PI;
  return 2.0 * M_PI;
}

// What fitting a model needs of it: its slice signature, surface samples and box.
struct ItemShape {
  Signature sig;
  Samples samples;
  V2 extent{0, 0};
  double size_tolerance = 0.0;
};

ItemShape item_shape(const fmdb::ModelRecord& m, double tolerance) {
  ItemShape shape;
  Signature& sig = shape.sig;
  sig = signature_of(m);
  shape.samples = sample_surface(m.mesh);
  const Samples& samples = shape.samples;
  // The slice's footprint is the model's own within it (a chair's seat with its back's foot).
  {
    V2 lo(1e30, 1e30), hi(-1e30, -1e30);
    for (const V3& p : samples.p) {
      if (p.z() < sig.z0 || p.z() > sig.z1) continue;
      lo = lo.cwiseMin(p.head<2>());
      hi = hi.cwiseMax(p.head<2>());
    }
    if (hi.x() > lo.x()) {
      sig.length = hi.x() - lo.x();
      sig.width = hi.y() - lo.y();
      if (sig.width > sig.length) std::swap(sig.length, sig.width);  // the region's major axis is its longer side
    }
  }
  // The slice's extents carry the sampling and the edges' mixed pixels: a share of the size.
  shape.size_tolerance = std::max(tolerance, kSizeShare * std::max(sig.length, sig.width));
  shape.extent = (samples.hi - samples.lo).head<2>();
  return shape;
}

// A fit of a model at one place, scored on what the stations saw.
struct PlaceFit {
  Fit fit;
  double err = 0.0;                  // the recogniser's criterion
  std::vector<std::size_t> targets;  // the room's points it was fitted to
  std::string how;
};

// Every proposal's starts fitted to the room's untaken points; the best few places scored
// again on the surface the stations saw, best first.
std::vector<PlaceFit> fit_places(const Candidate& c, const ItemShape& shape, const RoomCloud& rc, const std::vector<Proposal>& proposals,
                                 const FurnitureConfig& config, double pixel, double spacing) {
  const Samples& samples = shape.samples;
  const V2 extent = shape.extent;
  const V3& model_lo = samples.lo;
  const V3& model_hi = samples.hi;
  auto tp = std::chrono::steady_clock::now();
  std::vector<PlaceFit> tried;
  // Every proposal's starts in one batch on the threads given, then every refinement in one:
  // a proposal has only a few starts worth refining, too few to keep the threads busy alone.
  struct ProposalWork {
    std::vector<V3> target;
    std::vector<std::size_t> target_index;
    std::unique_ptr<reg::KdTree> tree;
    double floor_z = 0.0;
    bool both_ways = false;  // ICP both ways round: the scan lines there farther apart than its finest reach
    std::vector<Fit> coarse, fits;
    std::vector<char> refined;
  };
  std::vector<ProposalWork> work(proposals.size());
  const double target_reach = 0.5 * std::hypot(extent.x(), extent.y()) + 0.15;
  parallel_for_each_index(proposals.size(), config.threads, [&](std::size_t p) {
    ProposalWork& pw = work[p];
    std::vector<Eigen::Vector3f> tf;
    for (std::size_t i = 0; i < rc.points.size(); ++i) {
      if (rc.alive[i] && (rc.points[i].head<2>() - proposals[p].centre).norm() < target_reach) {
        pw.target.push_back(rc.points[i]);
        pw.target_index.push_back(i);
        tf.push_back(rc.points[i].cast<float>());
      }
    }
    pw.tree = std::make_unique<reg::KdTree>(std::move(tf));
    pw.floor_z = proc::z_on(rc.floor, proposals[p].centre);
    // The lines' spacing at the item: the angular step times the nearest station's range, or
    // the cloud's own spacing where the step is not known (imported scans).
    double nearest_station = std::numeric_limits<double>::infinity();
    for (const V3& st : rc.stations) nearest_station = std::min(nearest_station, (st.head<2>() - proposals[p].centre).norm());
    const double line_spacing = config.angular_step_rad > 0.0 && std::isfinite(nearest_station) ? config.angular_step_rad * nearest_station : spacing;
    pw.both_ways = line_spacing > kIcpReach[std::size(kIcpReach) - 1];
    pw.coarse.resize(proposals[p].starts.size());
    pw.fits.resize(proposals[p].starts.size());
    pw.refined.assign(proposals[p].starts.size(), 0);
  });
  std::vector<std::pair<std::size_t, std::size_t>> jobs;
  for (std::size_t p = 0; p < proposals.size(); ++p) {
    for (std::size_t k = 0; k < proposals[p].starts.size(); ++k) jobs.emplace_back(p, k);
  }
  parallel_for_each_index(jobs.size(), config.threads, [&](std::size_t j) {
    const auto [p, k] = jobs[j];
    ProposalWork& pw = work[p];
    const auto& start = proposals[p].starts[k];
    pw.coarse[k] = refine(samples, *pw.tree, pw.target, rc.stations, pose_xy_yaw(start.first, pw.floor_z, start.second), config.fit_inlier_m,
                          pw.both_ways, true);
  });
  for (ProposalWork& pw : work) {
    std::vector<std::size_t> ranked(pw.coarse.size());
    std::iota(ranked.begin(), ranked.end(), std::size_t{0});
    std::stable_sort(ranked.begin(), ranked.end(), [&](std::size_t a, std::size_t b) { return pw.coarse[a].d < pw.coarse[b].d; });
    // The best few, but a start the coarse stage brought to where a better one already is
    // (within a centimetre and a degree) would only be refined to the same place again.
    std::vector<std::size_t> chosen;
    for (std::size_t k = 0; k < std::min(kStartsRefined, ranked.size()); ++k) {
      const Eigen::Isometry3d& T = pw.coarse[ranked[k]].T;
      const bool again = std::any_of(chosen.begin(), chosen.end(), [&](std::size_t q) {
        const Eigen::Isometry3d& U = pw.coarse[q].T;
        return (T.translation() - U.translation()).norm() < 0.01 && Eigen::AngleAxisd(T.linear().transpose() * U.linear()).angle() < M_PI / 180.0;
      });
      if (again) continue;
      pw.refined[ranked[k]] = 1;
      chosen.push_back(ranked[k]);
    }
  }
  jobs.erase(std::remove_if(jobs.begin(), jobs.end(), [&](const auto& job) { return !work[job.first].refined[job.second]; }), jobs.end());
  parallel_for_each_index(jobs.size(), config.threads, [&](std::size_t j) {
    const auto [p, k] = jobs[j];
    ProposalWork& pw = work[p];
    Fit f = refine(samples, *pw.tree, pw.target, rc.stations, pw.coarse[k].T, config.fit_inlier_m, pw.both_ways, false, true);
    // A wardrobe's back stands to a wall: of the two ways round a plain box, the one whose
    // back (the model's -y face) is nearer a wall.
    if (c.model.cls == "wardrobe") {
      const auto back_gap = [&](const Eigen::Isometry3d& T) {
        const V3 back = T * V3(0, -0.5 * c.model.geometry.width, 0.5 * c.model.geometry.height);
        double gap = 1e9;
        for (const auto& w : rc.walls) gap = std::min(gap, std::abs(w.head<3>().dot(back) + w.w()));
        return gap;
      };
      const Eigen::Isometry3d turned = f.T * Eigen::AngleAxisd(M_PI, V3::UnitZ());
      if (back_gap(turned) < back_gap(f.T)) f = refine(samples, *pw.tree, pw.target, rc.stations, turned, config.fit_inlier_m, pw.both_ways);
    }
    pw.fits[k] = f;
  });
  for (std::size_t p = 0; p < proposals.size(); ++p) {
    const ProposalWork& pw = work[p];
    const auto& starts = proposals[p].starts;
    for (std::size_t k = 0; k < starts.size(); ++k) {
      const Fit& f = pw.fits[k];
      spdlog::debug("  start ({:.2f}, {:.2f}) yaw {:.0f}: coarse d {:.2f} cm, {}", starts[k].first.x(), starts[k].first.y(), starts[k].second * 180 / M_PI,
                    100 * pw.coarse[k].d, pw.refined[k] ? "refined: d " + std::to_string(100 * f.d).substr(0, 4) + " cm, P " + std::to_string(f.p).substr(0, 4) + " %" : "pruned");
      if (!pw.refined[k]) continue;
      const double yaw_deg = std::remainder(starts[k].second, 2.0 * M_PI) * 180.0 / M_PI;
      tried.push_back({f, proposals[p].err, pw.target_index, proposals[p].how + ", start yaw " + std::to_string(static_cast<int>(std::lround(yaw_deg))) + " deg"});
    }
  }
  spdlog::debug("  fits in {:.3f} s", std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count());
  tp = std::chrono::steady_clock::now();
  // The best few places by their facing surface (one fit per place: the starts of one region
  // converge together; only those nearly as good as the best, for the occlusion test costs a
  // ray march per sample), scored again on what the stations could see: at 1 deg steps a
  // region elsewhere of the item's size can fit the facing surface as well as its own, and
  // loses once occlusion is reasoned.
  std::stable_sort(tried.begin(), tried.end(), [](const PlaceFit& x, const PlaceFit& y) { return x.fit.d < y.fit.d; });
  {
    std::vector<PlaceFit> places;
    for (PlaceFit& t : tried) {
      const bool seen = std::any_of(places.begin(), places.end(), [&](const PlaceFit& q) {
        return (q.fit.T.translation().head<2>() - t.fit.T.translation().head<2>()).norm() < 0.25 * std::min(extent.x(), extent.y());
      });
      const bool close_to_best = places.empty() || t.fit.d <= kScoredMargin * places.front().fit.d + 0.0025;
      if (!seen && close_to_best && places.size() < kFitsScored && t.fit.d < 1e8) places.push_back(std::move(t));
    }
    tried = std::move(places);
  }
  // Each place scored on its own (its own occluders): side by side on the threads given.
  parallel_for_each_index(tried.size(), config.threads, [&](std::size_t place) {
    PlaceFit& t = tried[place];
    // Everything of the room near it, taken or not, may hide a part of it from a station.
    std::vector<Eigen::Vector3f> near, alive_near;
    const V2 at = t.fit.T.translation().head<2>();
    const double reach = 0.5 * std::hypot(extent.x(), extent.y()) + 1.2;
    const Eigen::Isometry3d item_world = t.fit.T.inverse();
    for (std::size_t i = 0; i < rc.points.size(); ++i) {
      if ((rc.points[i].head<2>() - at).norm() >= reach) continue;
      if (rc.alive[i]) alive_near.push_back(rc.points[i].cast<float>());
      // Occluders are the room's other things: a ray leaving a tabletop at a grazing angle
      // runs along the top's own points for a while.
      const V3 q = item_world * rc.points[i];
      if ((q.array() >= model_lo.array() - 0.02).all() && (q.array() <= model_hi.array() + 0.02).all()) continue;
      near.push_back(rc.points[i].cast<float>());
    }
    const reg::KdTree occluders(std::move(near)), cloud_near(std::move(alive_near));
    const Fit scored = visible_score(samples, t.fit, cloud_near, occluders, rc, config.fit_inlier_m, pixel,
                                     spacing, config.angular_step_rad);
    spdlog::debug("  {} at ({:.2f}, {:.2f}) yaw {:.1f} deg: fit d {:.2f} cm P {:.1f} % on its facing surface, d {:.2f} cm P {:.1f} % on what the stations saw",
                  c.item.fm_id, at.x(), at.y(), yaw_of(t.fit.T) * 180.0 / M_PI, 100 * t.fit.d, t.fit.p, 100 * scored.d, scored.p);
    t.fit = scored;
  });
  spdlog::debug("  scored in {:.3f} s", std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count());
  std::stable_sort(tried.begin(), tried.end(), [](const PlaceFit& x, const PlaceFit& y) { return x.fit.d < y.fit.d; });
  return tried;
}

// The cloud's own error: its noise, and half its spacing (a merged cloud's voxels).
bool fits_well(const Fit& f, const proc::BuildingModel& model) {
  return f.d <= std::max({kMaxFitDistance, 4.0 * model.noise_sigma, 0.5 * model.point_spacing_p90}) && f.p >= kMinFitShare;
}

// Another tagged model of the item's class, still to be looked for (one looked for already and
// not found would never take the place), that may stand in the item's room, is of its size
// and whose recogniser proposes the item's place too, fitted there from its own symmetric
// starts: the first that fits there well and better than the item, if any.
const Candidate* better_rival(const Candidate& c, const ItemShape& shape, const PlaceFit& place, const std::vector<Candidate>& candidates,
                              const std::unordered_set<std::string>& looked_for, const std::map<std::string, ItemShape>& shapes,
                              const RoomCloud& rc, const FurnitureConfig& config, double pixel, const proc::BuildingModel& model) {
  std::unordered_set<std::string> tried_models;
  for (const Candidate& other : candidates) {
    if (other.model.cls != c.model.cls || other.model.name == c.model.name || looked_for.count(other.item.fm_id) > 0) continue;
    if (std::find(other.rooms.begin(), other.rooms.end(), rc.id) == other.rooms.end() || !tried_models.insert(other.model.name).second) continue;
    const ItemShape& rival = shapes.at(other.model.name);
    if (std::abs(rival.sig.length - shape.sig.length) > shape.size_tolerance || std::abs(rival.sig.width - shape.sig.width) > shape.size_tolerance) continue;
    // Only where the rival's own recogniser proposes it too (its leg pattern, its slice).
    const V2 centre = place.fit.T.translation().head<2>();
    const int close = std::max(1, static_cast<int>(std::round(0.03 / pixel)));
    const std::vector<Proposal> its_own = other.model.cls == "chair" ? chair_proposals(rc, other.model, rival.samples, pixel, model.point_spacing_p90)
                                                                     : region_proposals(rc, other.model, rival.sig, pixel, close, rival.size_tolerance);
    const double near = 0.25 * std::min(shape.extent.x(), shape.extent.y());
    if (std::none_of(its_own.begin(), its_own.end(), [&](const Proposal& q) { return (q.centre - centre).norm() < near; })) continue;
    Proposal at;
    at.centre = centre;
    for (const double yaw : symmetric_starts(other.model, yaw_of(place.fit.T))) at.starts.emplace_back(at.centre, yaw);
    at.how = "rival of " + c.item.fm_id;
    const std::vector<PlaceFit> fits = fit_places(other, rival, rc, {at}, config, pixel, model.point_spacing_p90);
    if (!fits.empty() && fits_well(fits.front().fit, model) && fits.front().fit.d < place.fit.d) return &other;
  }
  return nullptr;
}

std::string fmt_xy(const Eigen::Isometry3d& T) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f, %.2f", T.translation().x(), T.translation().y());
  return buf;
}

FurnitureResult recognise_furniture(const PointCloud& cloud_world, const proc::BuildingModel& model, const std::vector<V3>& stations,
                                    const std::vector<Candidate>& candidates, const FurnitureConfig& config) {
  const auto t0 = std::chrono::steady_clock::now();
  FurnitureResult result;
  const double pixel = config.pixel > 0 ? config.pixel : std::clamp(2.0 * model.point_spacing_p90, 0.01, 0.03);
  const double tolerance = config.size_tolerance > 0 ? config.size_tolerance : std::max(0.04, 3.0 * pixel);
  std::vector<RoomCloud> rooms(model.rooms.size());
  parallel_for_each_index(model.rooms.size(), config.threads, [&](std::size_t r) { rooms[r] = room_cloud(cloud_world, model, model.rooms[r], stations); });
  for (const auto& rc : rooms) spdlog::debug("furniture: room {}: {} points off its walls, floor and ceiling; {} stations", rc.id, rc.points.size(), rc.stations.size());
  std::vector<const Candidate*> order;
  for (const auto& c : candidates) order.push_back(&c);
  std::stable_sort(order.begin(), order.end(), [](const Candidate* a, const Candidate* b) { return order_of(a->model.cls) < order_of(b->model.cls); });
  // Each model's shape once: an item's own and, as a rival, for the items of its class.
  std::map<std::string, ItemShape> shapes;
  for (const auto& c : candidates) {
    if (shapes.count(c.model.name) == 0) shapes.emplace(c.model.name, item_shape(c.model, tolerance));
  }
  std::unordered_set<std::string> looked_for;  // placed or not found
  for (const Candidate* c : order) {
    looked_for.insert(c->item.fm_id);
    const ItemShape& shape = shapes.at(c->model.name);
    const Signature& sig = shape.sig;
    const Samples& samples = shape.samples;
    const V3& model_lo = samples.lo;  // the points inside the model's box are the item's once it is placed
    const V3& model_hi = samples.hi;
    bool placed = false;
    for (const std::string& room_id : c->rooms) {
      auto rit = std::find_if(rooms.begin(), rooms.end(), [&](const RoomCloud& r) { return r.id == room_id; });
      if (rit == rooms.end() || rit->points.empty()) continue;
      RoomCloud& rc = *rit;
      const int close = std::max(1, static_cast<int>(std::round(0.03 / pixel)));
      auto tp = std::chrono::steady_clock::now();
      std::vector<Proposal> proposals = c->model.cls == "chair" ? chair_proposals(rc, c->model, samples, pixel, model.point_spacing_p90)
                                                                : region_proposals(rc, c->model, sig, pixel, close, shape.size_tolerance);
      // A chair whose legs show too few spots (at 1 deg steps a 3 cm leg 3 m off is hit by
      // every other column, and one drawn up to a table hides some) is looked for by its seat,
      // as a table by its top: the own scene's chair at a table on the noisy profile.
      if (proposals.empty() && c->model.cls == "chair") proposals = region_proposals(rc, c->model, sig, pixel, close, shape.size_tolerance);
      spdlog::debug("furniture: {} ({}) in {}: {} proposals in {:.3f} s", c->item.fm_id, c->model.name, rc.id, proposals.size(),
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count());
      tp = std::chrono::steady_clock::now();
      // The best place, unless another tagged model of its class, still to be looked for, fits
      // it better: a round basket fits a square basket's place nearly as well as its own. The
      // places left to rivals go, and the rest are fitted again: only the places near the best
      // are scored, and the item's own may be among the others (the rough living room's round
      // basket, once the square one's place was proposed to it too).
      std::vector<Proposal> remaining = proposals;
      std::vector<PlaceFit> places;
      const PlaceFit* chosen = nullptr;
      const PlaceFit* poor = nullptr;
      constexpr int kRivalRounds = 3;
      for (int round = 0; round < kRivalRounds && chosen == nullptr && poor == nullptr && !remaining.empty(); ++round) {
        places = fit_places(*c, shape, rc, remaining, config, pixel, model.point_spacing_p90);
        std::vector<V2> left_to_rivals;
        for (const PlaceFit& place : places) {
          if (!fits_well(place.fit, model)) {
            poor = &place;
            break;
          }
          const Candidate* owner = better_rival(*c, shape, place, candidates, looked_for, shapes, rc, config, pixel, model);
          if (owner == nullptr) {
            chosen = &place;
            break;
          }
          left_to_rivals.push_back(place.fit.T.translation().head<2>());
          result.notes.push_back("item " + c->item.fm_id + " (" + c->model.name + "): the place at (" + fmt_xy(place.fit.T) + ") fits " +
                                 owner->item.fm_id + " (" + owner->model.name + ") better; left to it");
        }
        if (left_to_rivals.empty()) break;
        const double apart = 0.5 * std::max(sig.length, sig.width);
        std::erase_if(remaining, [&](const Proposal& pr) {
          return std::any_of(left_to_rivals.begin(), left_to_rivals.end(), [&](const V2& q) { return (pr.centre - q).norm() < apart; });
        });
      }
      if (chosen == nullptr) {
        if (poor != nullptr) {
          result.notes.push_back("item " + c->item.fm_id + " (" + c->model.name + "): regions of its size in room " + rc.id + " fitted poorly (best d " +
                                 std::to_string(poor->fit.d * 100).substr(0, 4) + " cm, P " + std::to_string(poor->fit.p).substr(0, 4) + " %); not placed there");
        }
        continue;
      }
      const Fit& winner = chosen->fit;
      const std::vector<std::size_t>& target_index = chosen->targets;
      // The points it explains are taken: inside its footprint, up to its height.
      const Eigen::Isometry3d inv = winner.T.inverse();
      // The points it explains: near its placed surface (not all of its box: a chair pushed
      // under a table keeps its own points for the chairs after the tables).
      std::vector<Eigen::Vector3f> surface;
      surface.reserve(samples.p.size());
      for (const V3& p : samples.p) surface.push_back((winner.T * p).cast<float>());
      const reg::KdTree placed_surface(std::move(surface));
      const double explained = std::max({0.025, 3.0 * model.noise_sigma, model.point_spacing_p90});
      for (const std::size_t i : target_index) {
        const V3 q = inv * rc.points[i];
        if (!((q.array() >= model_lo.array() - 0.03).all() && (q.array() <= model_hi.array() + 0.03).all())) continue;
        std::uint32_t k = 0;
        float d2 = 0;
        if (placed_surface.nearest(rc.points[i].cast<float>(), static_cast<float>(explained * explained), k, d2)) rc.alive[i] = 0;
      }
      Placement pl;
      pl.fm_id = c->item.fm_id;
      pl.tag = c->item.tag;
      pl.cls = c->model.cls;
      pl.model = c->model.name;
      pl.room = rc.id;
      pl.T_world_item = winner.T;
      pl.d_cm = 100.0 * winner.d;
      pl.p_pct = winner.p;
      pl.score = chosen->err;
      pl.how = chosen->how;
      result.placed.push_back(pl);
      placed = true;
      break;
    }
    if (!placed) {
      result.not_found.push_back(c->item.fm_id);
      result.notes.push_back("item " + c->item.fm_id + " (" + c->model.name + ", tag " + c->item.tag + "): tagged, not found in any room's cloud");
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace tlsbim::furn

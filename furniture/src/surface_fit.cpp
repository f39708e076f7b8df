#include "surface_fit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <unordered_map>

#include "tlsbim/common/log.hpp"

namespace tlsbim::furn::detail {

// Surface samples of a model, per square metre: about one per cm^2 (the clouds' spacing).
constexpr double kSamplesPerM2 = 10000.0;
// ICP iterations per stage, and the samples each iteration pairs.
constexpr int kIcpIterations = 15;
constexpr std::size_t kIcpSamples = 1000;
// Every start is first aligned coarsely (the widest stage, this many samples); the best few
// are refined fully: symmetric starts that the coarse stage already tells apart cost no more.
constexpr std::size_t kCoarseSamples = 600;
constexpr std::size_t kScoreSamples = 4000;  // a refined fit's score

namespace {

// Per station, a range image of the item's own placed surface (azimuth x elevation cells).
class SelfShadow {
 public:
  SelfShadow(const Samples& s, const Eigen::Isometry3d& T, const std::vector<V3>& stations)
      : samples_(s), T_world_item_(T), stations_(stations), cell_rad_(stations.size(), 0.0), cells_(stations.size()) {}
  // `cos_incidence`: the sample's normal against the ray to the station. A station's image is
  // made when it is first asked for: most samples are decided by their nearest station.
  bool hidden(std::size_t k, const V3& w, double cos_incidence) {
    if (!cells_[k]) build(k);
    const auto [key, r] = key_of(k, w);
    const auto it = cells_[k]->find(key);
    if (it == cells_[k]->end()) return false;
    const double c = std::clamp(cos_incidence, 0.05, 1.0);
    const double depth = 0.01 + kCell * std::sqrt(1.0 - c * c) / c;  // its own surface across one cell
    return r - it->second > std::min(depth, 0.10);
  }

 private:
  static constexpr double kCell = 0.02;
  void build(std::size_t k) {
    const double range = std::max(0.5, (T_world_item_.translation() - stations_[k]).norm());
    cell_rad_[k] = kCell / range;
    auto& cells = cells_[k].emplace();
    for (const V3& p : samples_.p) {
      const auto [key, r] = key_of(k, T_world_item_ * p);
      auto [it, inserted] = cells.try_emplace(key, r);
      if (!inserted) it->second = std::min(it->second, r);
    }
  }
  std::pair<std::int64_t, double> key_of(std::size_t k, const V3& w) const {
    const V3 d = w - stations_[k];
    const double r = d.norm();
    const auto az = static_cast<std::int64_t>(std::floor((std::atan2(d.y(), d.x()) + M_PI) / cell_rad_[k]));
    const auto el = static_cast<std::int64_t>(std::floor((std::atan2(d.z(), std::hypot(d.x(), d.y())) + M_PI) / cell_rad_[k]));
    return {az * 1000003 + el, r};
  }
  const Samples& samples_;
  const Eigen::Isometry3d T_world_item_;
  const std::vector<V3>& stations_;
  std::vector<double> cell_rad_;
  std::vector<std::optional<std::unordered_map<std::int64_t, double>>> cells_;
};

}  // namespace

Samples sample_surface(const TriangleMesh& mesh) {
  Samples s;
  for (const auto& t : mesh.triangles) {
    const V3 a = mesh.vertices[static_cast<std::size_t>(t[0])].cast<double>(), b = mesh.vertices[static_cast<std::size_t>(t[1])].cast<double>(),
             c = mesh.vertices[static_cast<std::size_t>(t[2])].cast<double>();
    const V3 cross = (b - a).cross(c - a);
    const double area = 0.5 * cross.norm();
    if (area < 1e-9) continue;
    const V3 n = cross.normalized();
    const int k = std::max(1, static_cast<int>(std::round(std::sqrt(area * kSamplesPerM2 * 2.0))));
    // A regular grid in barycentric coordinates: about one sample per square centimetre.
    for (int i = 0; i < k; ++i) {
      for (int j = 0; i + j < k; ++j) {
        const double u = (i + 1.0 / 3.0) / k, v = (j + 1.0 / 3.0) / k;
        s.p.push_back(a + u * (b - a) + v * (c - a));
        s.n.push_back(n);
      }
    }
  }
  std::vector<Eigen::Vector3f> points;
  points.reserve(s.p.size());
  for (const V3& q : s.p) points.push_back(q.cast<float>());
  s.tree = std::make_shared<const reg::KdTree>(std::move(points));
  if (!s.p.empty()) {
    s.lo = s.hi = s.p.front();
    for (const V3& q : s.p) {
      s.lo = s.lo.cwiseMin(q);
      s.hi = s.hi.cwiseMax(q);
    }
  }
  return s;
}

Eigen::Isometry3d pose_xy_yaw(const V2& c, double z, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, V3::UnitZ()).toRotationMatrix();
  T.translation() = V3(c.x(), c.y(), z);
  return T;
}

Fit refine(const Samples& s, const reg::KdTree& tree, const std::vector<V3>& target, const std::vector<V3>& stations,
           Eigen::Isometry3d T, double inlier_m, bool both_ways, bool coarse, bool from_coarse) {
  // Visible samples: facing a station of the room, not the underside.
  std::vector<std::size_t> visible;
  for (std::size_t i = 0; i < s.p.size(); ++i) {
    const V3 pw = T * s.p[i], nw = T.linear() * s.n[i];
    if (nw.z() < -0.5) continue;
    bool seen = false;
    for (const V3& st : stations) seen = seen || nw.dot(st - pw) > 0.0;
    if (seen) visible.push_back(i);
  }
  Fit fit;
  fit.visible = visible.size();
  if (visible.size() < 20) return fit;
  std::vector<char> is_visible(s.p.size(), 0);
  for (const std::size_t i : visible) is_visible[i] = 1;
  // The iterations run on a strided subset; the score on every visible sample.
  std::vector<std::size_t> subset;
  const std::size_t stride = std::max<std::size_t>(1, visible.size() / (coarse ? kCoarseSamples : kIcpSamples));
  for (std::size_t k = 0; k < visible.size(); k += stride) subset.push_back(visible[k]);
  // As many of the points the other way round (a dense room holds 10^5 near a wardrobe).
  const std::size_t target_stride = std::max<std::size_t>(1, target.size() / subset.size());
  for (const double reach : kIcpReach) {
    if (coarse && reach != kIcpReach[0]) break;
    if (from_coarse && reach == kIcpReach[0]) continue;
    for (int it = 0; it < kIcpIterations; ++it) {
      // both_ways (the scan lines at the item farther apart than the finest reach): each half
      // the weight, the model's samples to their nearest points and the points near the model
      // to their nearest samples. Most samples then have no point near and the few points
      // pair with many samples each; every point of the item, though, lies on the model
      // (noisy living room through the devices: mean d 0.31 -> 0.23 cm, worst 1.04 -> 0.86 cm).
      Eigen::Matrix4d A = Eigen::Matrix4d::Zero(), A_back = Eigen::Matrix4d::Zero();
      Eigen::Vector4d b = Eigen::Vector4d::Zero(), b_back = Eigen::Vector4d::Zero();
      int pairs = 0, back_pairs = 0;
      const auto add = [&](const V3& pw, const V3& nw, const V3& q, Eigen::Matrix4d& AA, Eigen::Vector4d& bb) {
        const double e = (pw - q).dot(nw);
        Eigen::Vector4d J;
        J << pw.cross(nw).z(), nw.x(), nw.y(), nw.z();
        const double w = 1.0 / (1.0 + (e * e) / (0.25 * reach * reach));  // Cauchy: clutter pulls little
        AA += w * J * J.transpose();
        bb -= w * J * e;
      };
      for (const std::size_t i : subset) {
        const V3 pw = T * s.p[i], nw = T.linear() * s.n[i];
        std::uint32_t k = 0;
        float d2 = 0;
        if (!tree.nearest(pw.cast<float>(), static_cast<float>(reach * reach), k, d2)) continue;
        add(pw, nw, target[k], A, b);
        ++pairs;
      }
      if (both_ways && s.tree) {
        const Eigen::Isometry3d inv = T.inverse();
        for (std::size_t t = 0; t < target.size(); t += target_stride) {
          const V3& q = target[t];
          const V3 qi = inv * q;
          if ((qi.array() < s.lo.array() - reach).any() || (qi.array() > s.hi.array() + reach).any()) continue;
          // The nearest sample of a face a station sees: a thin wall's two faces lie within
          // the noise of each other, and the one turned away was never scanned.
          std::uint32_t k = 0;
          float d2_nearest = 0;
          if (!s.tree->nearest(qi.cast<float>(), static_cast<float>(reach * reach), k, d2_nearest)) continue;
          if (!is_visible[k]) {
            constexpr std::size_t kFaces = 4;
            std::array<std::uint32_t, kFaces> idx{};
            std::array<float, kFaces> d2{};
            const std::size_t found = s.tree->knn(qi.cast<float>(), kFaces, idx.data(), d2.data());
            const auto* seen = std::find_if(idx.begin(), idx.begin() + static_cast<std::ptrdiff_t>(found), [&](std::uint32_t j) { return is_visible[j] != 0; });
            if (seen == idx.begin() + static_cast<std::ptrdiff_t>(found) || d2[static_cast<std::size_t>(seen - idx.begin())] > reach * reach) continue;
            k = *seen;
          }
          add(T * s.p[k], T.linear() * s.n[k], q, A_back, b_back);
          ++back_pairs;
        }
      }
      if (pairs < 10) break;
      if (back_pairs >= 10) {
        A = 0.5 * (A / pairs + A_back / back_pairs);
        b = 0.5 * (b / pairs + b_back / back_pairs);
      }
      A += 1e-6 * Eigen::Matrix4d::Identity();
      const Eigen::Vector4d x = A.ldlt().solve(b);
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      step.linear() = Eigen::AngleAxisd(x(0), V3::UnitZ()).toRotationMatrix();
      step.translation() = x.tail<3>();
      T = step * T;
      if (std::abs(x(0)) < 1e-5 && x.tail<3>().norm() < 5e-5) break;
    }
  }
  double sum = 0.0;
  int within = 0;
  // Scored on a strided subset as large as visible_score's: the score only ranks the places
  // (the kept ones are scored again on what the stations saw), and a wardrobe's 40 000
  // visible samples would cost more than all its iterations.
  std::vector<std::size_t> scored = subset;
  if (!coarse) {
    scored.clear();
    const std::size_t score_stride = std::max<std::size_t>(1, visible.size() / kScoreSamples);
    for (std::size_t k = 0; k < visible.size(); k += score_stride) scored.push_back(visible[k]);
  }
  for (const std::size_t i : scored) {
    std::uint32_t k = 0;
    float d2 = 0;
    const double cap = 0.05;
    const double d = tree.nearest((T * s.p[i]).cast<float>(), static_cast<float>(cap * cap), k, d2) ? std::sqrt(d2) : cap;
    sum += d;
    within += d <= inlier_m;
  }
  fit.T = T;
  fit.d = sum / static_cast<double>(scored.size());
  fit.p = 100.0 * within / static_cast<double>(scored.size());
  return fit;
}

std::optional<double> support_distance(const reg::KdTree& cloud, const V3& p, const V3& n, double reach, double cap) {
  constexpr std::size_t kNeighbours = 8;
  std::array<std::uint32_t, kNeighbours> idx{};
  std::array<float, kNeighbours> d2{};
  const std::size_t found = cloud.knn(p.cast<float>(), kNeighbours, idx.data(), d2.data());
  std::array<double, kNeighbours> along{};
  std::size_t m = 0;
  for (std::size_t k = 0; k < found; ++k) {
    if (d2[k] > reach * reach) continue;
    along[m++] = std::abs(n.dot(cloud.points()[idx[k]].cast<double>() - p));
  }
  if (m == 0) return std::nullopt;
  std::nth_element(along.begin(), along.begin() + static_cast<std::ptrdiff_t>(m / 2), along.begin() + static_cast<std::ptrdiff_t>(m));
  return std::min(cap, along[m / 2]);
}



Fit visible_score(const Samples& s, const Fit& fit, const reg::KdTree& cloud, const reg::KdTree& occluders, const RoomCloud& rc,
                  double inlier_m, double step, double spacing, double angular_step_rad) {
  const std::vector<V3>& stations = rc.stations;
  constexpr double kReach = 1.2;  // occluders this far along the ray toward the station
  constexpr double kCap = 0.05;
  // A surface the scanner sampled every `spacing` has a point within spacing / sqrt(2) of any
  // spot on it: the cloud's support is looked for that far, and measured along the normal.
  const double reach = std::max(inlier_m, 0.75 * spacing);
  constexpr std::size_t kSamples = 3000;
  const float hit2 = static_cast<float>(std::pow(std::max(0.015, 0.75 * step), 2));
  std::vector<std::size_t> facing;
  for (std::size_t i = 0; i < s.p.size(); ++i) {
    const V3 nw = fit.T.linear() * s.n[i];
    if (nw.z() >= -0.5) facing.push_back(i);
  }
  const std::size_t stride = std::max<std::size_t>(1, facing.size() / kSamples);
  // The item hides parts of itself (a chair's seat its legs' inner faces, a table's top its
  // frame): per station, the nearest range of its placed surface in cells of 2 cm at the
  // item's distance; a sample farther than that by more than its own surface's depth across
  // a cell at its incidence is behind its own front, no evidence against the fit (two more
  // four-leg chairs found on the noisy school).
  SelfShadow shadow(s, fit.T, stations);
  std::vector<std::size_t> nearest_first(stations.size());
  double sum = 0.0;
  int within = 0, counted = 0, unresolved = 0;
  for (std::size_t k = 0; k < facing.size(); k += stride) {
    const std::size_t i = facing[k];
    const V3 pw = fit.T * s.p[i], nw = fit.T.linear() * s.n[i];
    if (rc.left_out(pw)) continue;
    // Which station sees it matters only for the line spacing; whether one does, in any order.
    std::iota(nearest_first.begin(), nearest_first.end(), std::size_t{0});
    if (angular_step_rad > 0.0) {
      std::sort(nearest_first.begin(), nearest_first.end(),
                [&](std::size_t a, std::size_t b) { return (stations[a] - pw).squaredNorm() < (stations[b] - pw).squaredNorm(); });
    }
    double seen_from = -1.0;  // the range of the nearest station that sees the sample
    for (const std::size_t at : nearest_first) {
      const V3 ray = stations[at] - pw;
      const double length = ray.norm();
      if (nw.dot(ray) <= 0.0 || length < 1e-6) continue;
      const V3 dir = ray / length;
      bool blocked = shadow.hidden(at, pw, nw.dot(dir));
      for (double t = 0.04; t < std::min(length, kReach) && !blocked; t += step) {
        std::uint32_t idx = 0;
        float d2 = 0;
        blocked = occluders.nearest((pw + t * dir).cast<float>(), hit2, idx, d2);
      }
      if (!blocked) {
        seen_from = length;
        break;
      }
    }
    if (seen_from < 0.0) continue;
    const std::optional<double> support = support_distance(cloud, pw, nw, reach, kCap);
    if (!support && angular_step_rad * seen_from > reach) {
      ++unresolved;
      continue;
    }
    const double d = support.value_or(kCap);
    sum += d;
    within += d <= inlier_m;
    ++counted;
  }
  spdlog::debug("    visible: {} with support, {} between scan lines", counted, unresolved);
  if (unresolved > counted) {  // too few with support to leave the rest out
    sum += kCap * unresolved;
    counted += unresolved;
  }
  Fit out = fit;
  if (counted < 20) return out;  // too little seen to say more than the fit did
  out.d = sum / counted;
  out.p = 100.0 * within / counted;
  out.visible = static_cast<std::size_t>(counted) * stride;
  return out;
}

}  // namespace tlsbim::furn::detail

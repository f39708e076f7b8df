// Floor and ceiling slabs (paper: "Floor and ceiling segmentation"). The voxel space's size
// epsilon and origin are chosen together with the slabs: epsilon is fitted to the noise seen
// across the floor, then adjusted so that floor and ceiling both fall in one voxel layer of
// height epsilon (the thin parallelepipeds M_f and M_c), i.e. (ceiling - floor) = k epsilon.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "structure_internal.hpp"
#include "tlsbim/common/parallel.hpp"
#include <Eigen/Eigenvalues>

namespace tlsbim::proc::detail {
namespace {

constexpr double kBin = 0.002;  // z histogram bin
constexpr double kMinStoreyHeight = 1.5;

struct Peak {
  double z = 0.0;
  double mass = 0.0;
};

template <class Fn>
void for_each_index(const PointCloud& cloud, const std::vector<std::size_t>& subset, Fn&& fn) {
  if (subset.empty()) {
    for (std::size_t i = 0; i < cloud.size(); ++i) fn(i);
  } else {
    for (const std::size_t i : subset) fn(i);
  }
}

// Plane through the points within `half` of `plane`, refitted twice from first and second
// moments (PCA) without copying the points; normal kept on the side of `up`.
Eigen::Vector4d refit_slab(const PointCloud& cloud, const std::vector<std::size_t>& subset, Eigen::Vector4d plane,
                           double half, const Eigen::Vector3d& up, std::size_t& count) {
  for (int iteration = 0; iteration < 2; ++iteration) {
    const Eigen::Vector3f n = plane.head<3>().cast<float>();
    const auto d = static_cast<float>(plane.w()), h = static_cast<float>(half);
    // Moments about a point on the plane keep the sums well conditioned.
    const Eigen::Vector3f origin = (-plane.w() * plane.head<3>()).cast<float>();
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    std::size_t k = 0;
    for_each_index(cloud, subset, [&](std::size_t i) {
      const Eigen::Vector3f& p = cloud.points[i];
      if (std::abs(n.dot(p) + d) >= h) return;
      const Eigen::Vector3d q = (p - origin).cast<double>();
      sum += q;
      outer += q * q.transpose();
      ++k;
    });
    count = k;
    if (k < 3) break;
    const Eigen::Vector3d mean = sum / static_cast<double>(k);
    const Eigen::Matrix3d cov = outer / static_cast<double>(k) - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d normal = eig.eigenvectors().col(0);
    if (normal.dot(up) < 0) normal = -normal;
    const Eigen::Vector3d centroid = mean + origin.cast<double>();
    plane << normal, -normal.dot(centroid);
  }
  return plane;
}

}  // namespace

double height_above(const Eigen::Vector4d& plane, const Eigen::Vector3f& p) {
  return plane.head<3>().dot(p.cast<double>()) + plane.w();
}

Result<Slabs> find_slabs(const PointCloud& cloud, const std::vector<std::size_t>& subset, double fixed_epsilon,
                         const Slabs* hint, const std::vector<Eigen::Vector3d>& stations, double self_return_radius, double noise_hint,
                         std::vector<std::string>* notes, int threads) {
  const std::size_t n = subset.empty() ? cloud.size() : subset.size();
  if (n < 1000) return make_error(Errc::invalid_data, "too few points (" + std::to_string(n) + ") to find a floor and a ceiling");
  double z_lo = std::numeric_limits<double>::infinity(), z_hi = -z_lo;
  for_each_index(cloud, subset, [&](std::size_t i) {
    z_lo = std::min(z_lo, static_cast<double>(cloud.points[i].z()));
    z_hi = std::max(z_hi, static_cast<double>(cloud.points[i].z()));
  });
  if (hint != nullptr) {
    z_lo = std::max(z_lo, hint->floor_z - 0.5);
    z_hi = std::min(z_hi, hint->ceiling_z + 0.5);
  }
  z_lo -= 0.05;  // room for a peak at either end
  z_hi += 0.05;
  const auto bins = static_cast<std::size_t>(std::clamp((z_hi - z_lo) / kBin, 1.0, 200000.0)) + 1;
  std::vector<double> hist(bins, 0.0);
  for_each_index(cloud, subset, [&](std::size_t i) {
    const double z = cloud.points[i].z();
    if (z < z_lo || z > z_hi) return;
    hist[std::min(bins - 1, static_cast<std::size_t>((z - z_lo) / kBin))] += 1.0;
  });
  // Mass within +-1 cm of each bin; horizontal surfaces stand out as peaks.
  std::vector<double> mass(bins, 0.0);
  const std::size_t w = 5;
  double window = 0.0;
  for (std::size_t i = 0; i < bins + w; ++i) {
    if (i < bins) window += hist[i];
    if (i >= 2 * w + 1) window -= hist[i - 2 * w - 1];
    if (i >= w && i - w < bins) mass[i - w] = window;
  }
  std::vector<Peak> peaks;
  for (std::size_t i = 1; i + 1 < bins; ++i) {
    if (mass[i] >= mass[i - 1] && mass[i] > mass[i + 1] && mass[i] > 0.005 * static_cast<double>(n)) {
      // The window's mass is flat across a thin layer: place the peak at the layer's centroid.
      double weighted = 0.0, total = 0.0;
      for (std::size_t j = i - std::min(i, w); j <= std::min(bins - 1, i + w); ++j) {
        weighted += hist[j] * (static_cast<double>(j) + 0.5);
        total += hist[j];
      }
      peaks.push_back({z_lo + weighted / total * kBin, mass[i]});
    }
  }
  std::sort(peaks.begin(), peaks.end(), [](const Peak& a, const Peak& b) { return a.mass > b.mass; });
  // The platform's own returns form a dense horizontal ring around each station. A layer is
  // that ring when what it holds beyond its neighbourhood (the walls crossing it fill the
  // slices above and below alike) lies within self_return_radius of a station: 90 % of the
  // excess there, where a floor's or ceiling's reaches across the room.
  if (!stations.empty() && self_return_radius > 0.0) {
    const double r2 = self_return_radius * self_return_radius;
    std::vector<Peak> kept;
    for (const Peak& peak : peaks) {
      // Counts in quarters, exact in any order: each worker sums a chunk of the points.
      struct Tally {
        double in_layer = 0, near_in_layer = 0, around = 0, near_around = 0;
        std::vector<double> per_station;  // the layer's excess near each station
      };
      const std::size_t stride = std::max<std::size_t>(1, n / 400000);
      std::vector<Tally> tallies(worker_count(n, threads, 65536), Tally{0, 0, 0, 0, std::vector<double>(stations.size(), 0.0)});
      parallel_for(
          n, threads,
          [&](std::size_t begin, std::size_t end, std::size_t worker) {
            Tally& t = tallies[worker];
            for (std::size_t k = begin + (stride - begin % stride) % stride; k < end; k += stride) {
              const Eigen::Vector3f& p = cloud.points[subset.empty() ? k : subset[k]];
              const double dz = std::abs(static_cast<double>(p.z()) - peak.z);
              const bool layer = dz <= 0.01, beside = dz > 0.02 && dz <= 0.06;  // 2 cm, and 8 cm around it
              if (!layer && !beside) continue;
              bool near = false;
              for (std::size_t s = 0; s < stations.size(); ++s) {
                if ((p.head<2>().cast<double>() - stations[s].head<2>()).squaredNorm() < r2) {
                  near = true;
                  t.per_station[s] += layer ? 1.0 : -0.25;
                  break;
                }
              }
              (layer ? t.in_layer : t.around) += 1.0;
              (layer ? t.near_in_layer : t.near_around) += near ? 1.0 : 0.0;
            }
          },
          65536);
      double in_layer = 0, near_in_layer = 0, around = 0, near_around = 0;
      std::vector<double> per_station(stations.size(), 0.0);
      for (const Tally& t : tallies) {
        in_layer += t.in_layer;
        near_in_layer += t.near_in_layer;
        around += t.around;
        near_around += t.near_around;
        for (std::size_t s = 0; s < stations.size(); ++s) per_station[s] += t.per_station[s];
      }
      const double excess = in_layer - around / 4.0, near_excess = near_in_layer - near_around / 4.0;
      // The ring is the platform's own: at every station, about as dense at each (the head
      // stands at one height on its floor); chair seats or a table beside some stations are not.
      std::size_t ringed = 0;
      const double fair_share = near_excess / static_cast<double>(stations.size());
      for (const double e : per_station) ringed += near_excess > 0.0 && e > 0.25 * fair_share ? 1u : 0u;
      if (excess > 0.0 && near_excess > 0.9 * excess && ringed == stations.size()) {
        if (notes != nullptr) {
          char buf[200];
          std::snprintf(buf, sizeof buf, "a horizontal layer at z = %.2f m lies around the stations (the platform's own returns); not a floor or ceiling", peak.z);
          notes->emplace_back(buf);
        }
        continue;
      }
      kept.push_back(peak);
    }
    peaks = std::move(kept);
  }
  const Peak* floor_peak = nullptr;
  const Peak* ceiling_peak = nullptr;
  if (hint != nullptr) {
    for (const auto& p : peaks) {
      if (floor_peak == nullptr && std::abs(p.z - hint->floor_z) < 0.15) floor_peak = &p;
      if (ceiling_peak == nullptr && std::abs(p.z - hint->ceiling_z) < 0.15) ceiling_peak = &p;
    }
  } else if (!peaks.empty()) {
    const Peak* first = &peaks[0];
    for (const auto& p : peaks) {
      if (std::abs(p.z - first->z) > kMinStoreyHeight) {
        floor_peak = p.z < first->z ? &p : first;
        ceiling_peak = p.z < first->z ? first : &p;
        break;
      }
    }
  }
  if (floor_peak == nullptr || ceiling_peak == nullptr) {
    std::string found = peaks.empty() ? "none" : "";
    for (std::size_t i = 0; i < std::min<std::size_t>(3, peaks.size()); ++i) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%sz = %.2f m (%.0f points)", i ? ", " : "", peaks[i].z, peaks[i].mass);
      found += buf;
    }
    return make_error(Errc::invalid_data, "no floor and ceiling found: need two horizontal surfaces at least " +
                                              std::to_string(kMinStoreyHeight).substr(0, 3) + " m apart; horizontal surfaces seen: " + found);
  }

  Slabs s;
  // Noise across the floor slab: 1.4826 x median absolute deviation of z within +-3 cm (or
  // 4 sigma of the cloud's measured noise, when larger).
  std::vector<float> dz;
  const double noise_window = std::max(0.03, 4.0 * noise_hint);
  for_each_index(cloud, subset, [&](std::size_t i) {
    const double d = cloud.points[i].z() - floor_peak->z;
    if (std::abs(d) < noise_window) dz.push_back(static_cast<float>(d));
  });
  auto median = [](std::vector<float> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return static_cast<double>(v[v.size() / 2]);
  };
  const double centre = median(dz);
  for (auto& d : dz) d = static_cast<float>(std::abs(d - centre));
  s.sigma = std::max(1e-4, 1.4826 * median(dz));
  const double height = ceiling_peak->z - floor_peak->z;
  const double epsilon = fixed_epsilon > 0 ? fixed_epsilon : std::clamp(6.0 * s.sigma, 0.005, 0.05);
  const double layers = std::max(1.0, std::round(height / epsilon));
  s.epsilon = height / layers;

  const Eigen::Vector4d floor_guess(0, 0, 1, -(floor_peak->z + centre));
  const Eigen::Vector4d ceiling_guess(0, 0, -1, ceiling_peak->z);
  s.floor_plane = refit_slab(cloud, subset, floor_guess, 0.5 * s.epsilon, Eigen::Vector3d::UnitZ(), s.floor_points);
  s.ceiling_plane = refit_slab(cloud, subset, ceiling_guess, 0.5 * s.epsilon, -Eigen::Vector3d::UnitZ(), s.ceiling_points);
  if (s.floor_plane.z() < std::cos(0.1) || -s.ceiling_plane.z() < std::cos(0.1)) {
    return make_error(Errc::invalid_data, "no floor and ceiling found: the densest layers (z = " + std::to_string(floor_peak->z).substr(0, 5) +
                                              " and " + std::to_string(ceiling_peak->z).substr(0, 5) + " m) are not horizontal surfaces");
  }
  s.floor_z = -s.floor_plane.w() / s.floor_plane.z();
  s.ceiling_z = -s.ceiling_plane.w() / s.ceiling_plane.z();
  return s;
}

}  // namespace tlsbim::proc::detail

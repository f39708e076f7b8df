#include "tlsbim/registration/global_match.hpp"

#include <pcl/features/fpfh_omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/search/kdtree.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>

#include "tlsbim/common/random.hpp"

namespace tlsbim::reg {

struct GlobalFeatures::Impl {
  std::vector<Eigen::Vector3f> points;
  pcl::PointCloud<pcl::FPFHSignature33>::Ptr descriptors{new pcl::PointCloud<pcl::FPFHSignature33>};
  pcl::KdTreeFLANN<pcl::FPFHSignature33> index;
};

GlobalFeatures::GlobalFeatures() : impl_(std::make_unique<Impl>()) {}
GlobalFeatures::~GlobalFeatures() = default;
GlobalFeatures::GlobalFeatures(GlobalFeatures&&) noexcept = default;
GlobalFeatures& GlobalFeatures::operator=(GlobalFeatures&&) noexcept = default;
std::size_t GlobalFeatures::size() const { return impl_->points.size(); }

Result<GlobalFeatures> compute_global_features(const std::vector<Eigen::Vector3f>& points, const std::vector<Eigen::Vector3f>& normals,
                                               const GlobalMatchConfig& config) {
  if (points.size() != normals.size()) return make_error(Errc::invalid_argument, "global features: points and normals differ in number");
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr cloud_normals(new pcl::PointCloud<pcl::Normal>);
  GlobalFeatures features;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (normals[i].squaredNorm() < 0.5f) continue;
    cloud->push_back(pcl::PointXYZ(points[i].x(), points[i].y(), points[i].z()));
    cloud_normals->push_back(pcl::Normal(normals[i].x(), normals[i].y(), normals[i].z()));
    features.impl().points.push_back(points[i]);
  }
  if (cloud->size() < 50) {
    return make_error(Errc::invalid_data, "global features: only " + std::to_string(cloud->size()) + " points with normals (need 50)");
  }
  pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fpfh;
  fpfh.setNumberOfThreads(static_cast<unsigned>(std::max(config.threads, 0)));
  fpfh.setInputCloud(cloud);
  fpfh.setInputNormals(cloud_normals);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  fpfh.setSearchMethod(tree);
  fpfh.setRadiusSearch(config.feature_radius_m);
  fpfh.compute(*features.impl().descriptors);
  // A point whose support is empty gets NaN histograms; keep them out of the index.
  for (auto& d : features.impl().descriptors->points) {
    for (float& v : d.histogram) {
      if (!std::isfinite(v)) v = 0.0f;
    }
  }
  features.impl().index.setInputCloud(features.impl().descriptors);
  return features;
}

namespace {

struct Match {
  Eigen::Vector3f source, target;
};

// Mutual nearest neighbours in feature space.
std::vector<Match> correspondences(const GlobalFeatures::Impl& target, const GlobalFeatures::Impl& source) {
  std::vector<int> t_of_s(source.points.size(), -1);
  std::vector<int> index(1);
  std::vector<float> d2(1);
  for (std::size_t i = 0; i < source.points.size(); ++i) {
    if (target.index.nearestKSearch(source.descriptors->points[i], 1, index, d2) == 1) t_of_s[i] = index[0];
  }
  std::vector<Match> matches;
  for (std::size_t i = 0; i < source.points.size(); ++i) {
    const int j = t_of_s[i];
    if (j < 0) continue;
    if (source.index.nearestKSearch(target.descriptors->points[static_cast<std::size_t>(j)], 1, index, d2) == 1 &&
        index[0] == static_cast<int>(i)) {
      matches.push_back({source.points[i], target.points[static_cast<std::size_t>(j)]});
    }
  }
  return matches;
}

std::size_t count_inliers(const std::vector<Match>& matches, const std::vector<std::size_t>& subset, const Eigen::Matrix3f& R,
                          const Eigen::Vector3f& t, float inlier2) {
  std::size_t n = 0;
  for (std::size_t k : subset) n += (R * matches[k].source + t - matches[k].target).squaredNorm() < inlier2 ? 1u : 0u;
  return n;
}

}  // namespace

std::vector<GlobalHypothesis> global_match(const GlobalFeatures& target_features, const GlobalFeatures& source_features,
                                           const GlobalMatchConfig& config) {
  const std::vector<Match> matches = correspondences(target_features.impl(), source_features.impl());
  std::vector<GlobalHypothesis> out;
  if (matches.size() < 4) return out;
  Rng rng(config.seed);
  std::vector<std::size_t> all(matches.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  std::vector<std::size_t> subset = all;
  if (subset.size() > config.scoring_subset) {
    for (std::size_t i = 0; i < config.scoring_subset; ++i) std::swap(subset[i], subset[i + rng.next() % (subset.size() - i)]);
    subset.resize(config.scoring_subset);
  }
  const auto inlier2 = static_cast<float>(config.inlier_m * config.inlier_m);
  const auto separation2 = static_cast<float>(config.min_pair_separation_m * config.min_pair_separation_m);
  struct Candidate {
    double yaw;
    Eigen::Vector3f t;
    std::size_t score;
  };
  std::vector<Candidate> candidates;
  for (int it = 0; it < config.iterations; ++it) {
    const Match& a = matches[rng.next() % matches.size()];
    const Match& b = matches[rng.next() % matches.size()];
    const Eigen::Vector3f ds = b.source - a.source, dt = b.target - a.target;
    if (ds.head<2>().squaredNorm() < separation2) continue;
    // The pair must be congruent under a rotation about z: same length, same height step.
    if (std::abs(ds.norm() - dt.norm()) > config.inlier_m || std::abs(ds.z() - dt.z()) > config.inlier_m) continue;
    const double yaw = std::atan2(dt.y(), dt.x()) - std::atan2(ds.y(), ds.x());
    const Eigen::Matrix3f R = Eigen::AngleAxisf(static_cast<float>(yaw), Eigen::Vector3f::UnitZ()).toRotationMatrix();
    const Eigen::Vector3f t = 0.5f * (a.target - R * a.source + b.target - R * b.source);
    const std::size_t score = count_inliers(matches, subset, R, t, inlier2);
    if (score >= 3) candidates.push_back({yaw, t, score});
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) { return x.score > y.score; });
  const double distinct_rad = config.distinct_deg * 3.14159265358979323846 / 180.0;
  for (const Candidate& c : candidates) {
    if (out.size() >= config.max_hypotheses) break;
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisd(c.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T.translation() = c.t.cast<double>();
    const bool duplicate = std::any_of(out.begin(), out.end(), [&](const GlobalHypothesis& h) {
      return (h.T_target_source.translation() - T.translation()).norm() < config.distinct_m &&
             rotation_angle_between(h.T_target_source, T) < distinct_rad;
    });
    if (duplicate) continue;
    GlobalHypothesis h;
    h.T_target_source = T;
    h.correspondences = matches.size();
    h.inliers = count_inliers(matches, all, T.linear().cast<float>(), c.t, inlier2);
    out.push_back(h);
  }
  std::sort(out.begin(), out.end(), [](const GlobalHypothesis& x, const GlobalHypothesis& y) { return x.inliers > y.inliers; });
  return out;
}

}  // namespace tlsbim::reg

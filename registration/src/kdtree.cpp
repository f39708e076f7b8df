#include "tlsbim/registration/kdtree.hpp"

#include <limits>
#include <nanoflann.hpp>

namespace tlsbim::reg {
namespace {

struct Adaptor {
  const std::vector<Eigen::Vector3f>* points;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*points)[i][static_cast<Eigen::Index>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Adaptor>, Adaptor, 3, std::uint32_t>;

// nanoflann result set for "the nearest point within a radius": the radius is the initial
// worst distance, so whole subtrees beyond it are never visited.
struct NearestWithin {
  float worst;
  std::uint32_t index = std::numeric_limits<std::uint32_t>::max();
  explicit NearestWithin(float max_distance_sq) : worst(max_distance_sq) {}
  bool full() const { return true; }
  std::size_t size() const { return index == std::numeric_limits<std::uint32_t>::max() ? 0 : 1; }
  bool addPoint(float distance_sq, std::uint32_t i) {
    if (distance_sq < worst) {
      worst = distance_sq;
      index = i;
    }
    return true;
  }
  float worstDist() const { return worst; }
};

}  // namespace

struct KdTree::Impl {
  std::vector<Eigen::Vector3f> points;
  Adaptor adaptor{&points};
  std::unique_ptr<Index> index;
};

KdTree::KdTree() : impl_(std::make_unique<Impl>()) {}

KdTree::KdTree(std::vector<Eigen::Vector3f> points) : impl_(std::make_unique<Impl>()) {
  impl_->points = std::move(points);
  impl_->adaptor.points = &impl_->points;
  if (!impl_->points.empty()) {
    impl_->index = std::make_unique<Index>(3, impl_->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(12));
  }
}

KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

const std::vector<Eigen::Vector3f>& KdTree::points() const noexcept {
  static const std::vector<Eigen::Vector3f> none;
  return impl_ ? impl_->points : none;  // a moved-from tree is empty
}

bool KdTree::nearest(const Eigen::Vector3f& query, float max_distance_sq, std::uint32_t& index, float& distance_sq) const {
  if (!impl_ || !impl_->index) return false;
  NearestWithin result(max_distance_sq);
  impl_->index->findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (result.size() == 0) return false;
  index = result.index;
  distance_sq = result.worst;
  return true;
}

std::size_t KdTree::knn(const Eigen::Vector3f& query, std::size_t k, std::uint32_t* indices, float* distances_sq) const {
  if (!impl_ || !impl_->index || k == 0) return 0;
  nanoflann::KNNResultSet<float, std::uint32_t, std::size_t> result(k);
  result.init(indices, distances_sq);
  impl_->index->findNeighbors(result, query.data(), nanoflann::SearchParams());
  return result.size();
}

}  // namespace tlsbim::reg

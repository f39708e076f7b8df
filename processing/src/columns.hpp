// Internal: column candidates from the top slice of a room.
#pragma once

#include <vector>

#include "structure_internal.hpp"
#include "tlsbim/processing/model.hpp"

namespace tlsbim::proc::detail {

struct ColumnCandidate {
  Column::Shape shape = Column::Shape::circle;
  Eigen::Vector2d center{0, 0};
  double radius = 0.0;
  Eigen::Vector2d size{0, 0};
  double yaw = 0.0;
  double rms = 0.0;
  std::size_t points = 0;
};

// `slice`: indices of the room's points in the top slice, away from its walls.
std::vector<ColumnCandidate> find_column_candidates(const PointCloud& cloud, const std::vector<std::size_t>& slice,
                                                    const Grid& grid, const cv::Mat& room_mask, const StructureConfig& config);

// Distance from a floor-plan point to the candidate's cross-section outline.
double distance_to_column(const ColumnCandidate& c, const Eigen::Vector2d& p);

}  // namespace tlsbim::proc::detail

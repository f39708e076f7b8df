// The scene's ground truth in the form evaluation compares against (scene-format.md,
// "Derived ground truth"): walls as planes with extents, openings as rectangles in wall
// coordinates, columns, rooms and furniture poses with their meshes.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/mesh.hpp"
#include "tlsbim/scene/building.hpp"
#include "tlsbim/scene/scene.hpp"

namespace tlsbim::sim {

struct GtFurniture {
  std::string fm_id;
  std::string model;
  FurnitureClass cls = FurnitureClass::table;
  std::string room;
  std::string tag;
  Eigen::Isometry3d T_world_item = Eigen::Isometry3d::Identity();
};

struct GroundTruth {
  std::string scene;
  std::vector<WallFace> walls;
  std::vector<GtFurniture> furniture;
  // Room adjacency through openings: pairs of room indices.
  std::vector<std::pair<int, int>> room_links;
};

GroundTruth derive_ground_truth(const Scene& scene);

// ground_truth.json as documented in docs/ground-truth.md.
nlohmann::json to_json(const Scene& scene, const GroundTruth& truth);

// Writes DIR/ground_truth.json and DIR/furniture/<model>.ply (item frame meshes).
Status write_ground_truth(const std::filesystem::path& dir, const Scene& scene);

}  // namespace tlsbim::sim

// poses.json written by registration (format tlsbim-poses/1, source "registration"; the
// layout of ground_truth/poses.json plus per-station status and every pose-graph edge).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/registration/register_session.hpp"

namespace tlsbim::reg {

nlohmann::json poses_to_json(const SessionRegistration& registration, const std::string& scene, double voxel_size);

Status write_poses(const std::filesystem::path& path, const SessionRegistration& registration, const std::string& scene,
                   double voxel_size);

}  // namespace tlsbim::reg

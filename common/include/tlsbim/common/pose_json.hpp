// Poses in JSON files: a row-major 4x4 matrix under the pose's frame name, e.g.
// "T_world_scan": [r00, r01, r02, tx, ..., 0, 0, 0, 1].
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/pose.hpp"

namespace tlsbim {

nlohmann::json pose_to_json(const Pose& T);

// Reads doc[key]; the error names `where` (file and element) and the key.
Result<Pose> pose_from_json(const nlohmann::json& doc, const std::string& key, const std::string& where);

}  // namespace tlsbim

// JSON forms of the records' parts, shared by the database (its geometry and pose columns)
// and the exchange files.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/pose_json.hpp"
#include "tlsbim/fmdb/records.hpp"

namespace tlsbim::fmdb {

nlohmann::json geometry_to_json(const Geometry& g);
// Errors name `who` and the key.
Result<Geometry> geometry_from_json(const nlohmann::json& j, const std::string& who);

nlohmann::json mesh_to_json(const TriangleMesh& m);
Result<TriangleMesh> mesh_from_json(const nlohmann::json& j, const std::string& who);

// A pose column: {"T_world_item": [16 numbers]}.
inline nlohmann::json pose_to_json(const Eigen::Isometry3d& T) { return {{"T_world_item", tlsbim::pose_to_json(T)}}; }
inline Result<Eigen::Isometry3d> pose_from_json_text(const std::string& text, const std::string& who) {
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return make_error(Errc::parse_error, who + ": pose is not JSON");
  return tlsbim::pose_from_json(j, "T_world_item", who);
}

}  // namespace tlsbim::fmdb

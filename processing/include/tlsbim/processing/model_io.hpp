// model.json and model.obj (DESIGN.md "Building model"; docs/model-format.md).
#pragma once

#include <filesystem>
#include <nlohmann/json_fwd.hpp>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/mesh.hpp"
#include "tlsbim/processing/model.hpp"

namespace tlsbim::proc {

nlohmann::json to_json(const BuildingModel& model);
Status write_model_json(const std::filesystem::path& path, const BuildingModel& model);
// model.json back into a model, for the stages that run from files (export, report). The
// B-Reps are not read back (Room::brep stays empty); furniture is not part of BuildingModel.
// A missing or mistyped field is an error naming the file and the field.
Result<BuildingModel> read_model_json(const std::filesystem::path& path);

// Every B-Rep face triangulated (faces with holes as fans around their outer loop is not
// enough, so inner loops are bridged), for viewers.
TriangleMesh model_mesh(const BuildingModel& model);
Status write_model_obj(const std::filesystem::path& path, const BuildingModel& model);

}  // namespace tlsbim::proc

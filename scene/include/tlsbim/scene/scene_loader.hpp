// Reading and validating scene files. Every rule of scene-format.md's "Validation" list is
// checked; the first violation comes back as one error naming file, line, key and reason.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/scene/scene.hpp"

namespace tlsbim::sim {

enum class SceneErrc {
  syntax = 1,        // not YAML
  unknown_key,
  missing_key,
  bad_value,         // wrong type, non-positive size, out-of-range index
  bad_outline,       // not simple, not counter-clockwise, too few vertices
  bad_opening,       // outside its edge, too high, overlapping another, window without sill
  intersection,      // furniture/clutter/column through a wall or through each other
  duplicate,         // id, FM id or tag used twice
  bad_reference,     // unknown room, opening or furniture model
  bad_station,       // outside every room or inside an object
  not_found,         // no such scene
};
const std::error_category& scene_category() noexcept;
std::error_code make_error_code(SceneErrc e) noexcept;

// Parses and validates scene text; `source` names it in messages (a path or "<string>").
Result<Scene> parse_scene(std::string_view yaml_text, const std::string& source);

// Reads and validates a scene file.
Result<Scene> load_scene(const std::filesystem::path& path);

// The directories searched for built-in scenes: $TLSBIM_SCENE_PATH (colon-separated), then
// the source tree's scenes/ compiled in.
std::vector<std::filesystem::path> scene_search_path();

// Resolves a scene name ("living-room") or a path to a .yaml file.
Result<std::filesystem::path> find_scene(const std::string& name_or_path);

// Built-in scenes found on the search path, sorted by name.
std::vector<std::filesystem::path> list_scenes();

}  // namespace tlsbim::sim

template <>
struct std::is_error_code_enum<tlsbim::sim::SceneErrc> : std::true_type {};

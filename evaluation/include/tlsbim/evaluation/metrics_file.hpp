// metrics.json (DESIGN.md, "Metrics"): one file, one block per stage. Each stage updates its
// own block; the others are kept.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "tlsbim/common/error.hpp"

namespace tlsbim::eval {

// Reads `path` if it exists, sets "scene" and doc[block] = value, writes it back atomically.
Status update_metrics(const std::filesystem::path& path, const std::string& scene, const std::string& block,
                      const nlohmann::json& value);

// Sets doc["timing_s"][stage] = seconds (and recomputes "total" as the sum of the stages).
Status record_stage_time(const std::filesystem::path& path, const std::string& stage, double seconds);

}  // namespace tlsbim::eval

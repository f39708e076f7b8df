#include "tlsbim/evaluation/metrics_file.hpp"

#include "tlsbim/common/file_io.hpp"

namespace tlsbim::eval {
namespace {

Result<nlohmann::json> read_or_empty(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) return nlohmann::json::object();
  auto doc = read_json(path);
  if (!doc) return std::move(doc).error();
  if (!doc->is_object()) return make_error(Errc::invalid_data, path.string() + ": metrics file is not a JSON object");
  return doc;
}

}  // namespace

Status update_metrics(const std::filesystem::path& path, const std::string& scene, const std::string& block,
                      const nlohmann::json& value) {
  auto doc = read_or_empty(path);
  if (!doc) return doc.error();
  if (!scene.empty()) (*doc)["scene"] = scene;
  (*doc)[block] = value;
  return write_json(path, *doc);
}

Status record_stage_time(const std::filesystem::path& path, const std::string& stage, double seconds) {
  auto doc = read_or_empty(path);
  if (!doc) return doc.error();
  auto& timing = (*doc)["timing_s"];
  if (!timing.is_object()) timing = nlohmann::json::object();
  timing[stage] = seconds;
  double total = 0.0;
  for (const auto& [key, v] : timing.items()) {
    if (key != "total" && v.is_number()) total += v.get<double>();
  }
  timing["total"] = total;
  return write_json(path, *doc);
}

}  // namespace tlsbim::eval

// The model stage's exports from the files it wrote: DIR/model.ifc and DIR/report.html from
// model.json (structure, openings, the placed furniture with the meshes of its FM models),
// metrics.json, poses.json, the session and the images.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pose_json.hpp"
#include "tlsbim/evaluation/report.hpp"
#include "tlsbim/fmdb/database.hpp"
#include "tlsbim/processing/model_io.hpp"

namespace tlsbim::app {

namespace fs = std::filesystem;

Result<std::vector<proc::IfcFurnitureItem>> placed_furniture(const fs::path& dir, const std::string& fm_database) {
  const fs::path model_file = dir / "model.json";
  auto doc = read_json(model_file);
  if (!doc) return std::move(doc).error();
  std::vector<proc::IfcFurnitureItem> furniture;
  const nlohmann::json& items = doc->contains("furniture") ? (*doc)["furniture"] : nlohmann::json::array();
  if (!items.empty()) {
    const fs::path fm_file = fm_database.empty() ? dir / "site.fmdb" : fs::path(fm_database);
    auto db = fmdb::Database::open(fm_file);
    if (!db) return Error{db.error().code, "the furniture of " + model_file.string() + " needs its models' meshes: " + db.error().message};
    for (std::size_t i = 0; i < items.size(); ++i) {
      const std::string where = model_file.string() + " furniture[" + std::to_string(i) + "]";
      proc::IfcFurnitureItem item;
      try {
        item.fm_id = items[i].at("fm_id").get<std::string>();
        item.tag = items[i].value("tag", "");
        item.cls = items[i].value("class", "");
        item.model = items[i].at("model").get<std::string>();
        item.room = items[i].value("room", "");
        item.d_cm = items[i].value("d_cm", 0.0);
        item.p_pct = items[i].value("P_pct", 0.0);
        item.score = items[i].value("score", 0.0);
      } catch (const std::exception& e) {
        return make_error(Errc::invalid_data, where + ": " + e.what());
      }
      auto pose = pose_from_json(items[i], "T_world_item", where);
      if (!pose) return std::move(pose).error();
      item.T_world_item = pose.value();
      auto record = db->find_model(item.model);
      if (!record) return std::move(record).error();
      if (!record->has_value()) return make_error(Errc::not_found, where + ": model \"" + item.model + "\" is not in " + fm_file.string());
      item.mesh = (*record)->mesh;
      furniture.push_back(std::move(item));
    }
  }
  return furniture;
}

Result<proc::IfcExport> write_model_ifc(const fs::path& dir, const fs::path& out_file, const std::string& fm_database) {
  auto furniture = placed_furniture(dir, fm_database);
  if (!furniture) return std::move(furniture).error();
  return write_model_ifc(dir, out_file, *furniture);
}

Result<proc::IfcExport> write_model_ifc(const fs::path& dir, const fs::path& out_file, const std::vector<proc::IfcFurnitureItem>& furniture) {
  auto model = proc::read_model_json(dir / "model.json");
  if (!model) return std::move(model).error();
  proc::IfcExportConfig config;
  auto session = read_json(dir / "session" / "session.json");
  config.site = session ? session->value("scene", dir.filename().string()) : dir.filename().string();
  if (config.site.empty()) config.site = "site";
  config.timestamp = acq::utc_now_iso8601();
  return proc::write_ifc(out_file, *model, furniture, config);
}

Result<eval::Report> write_model_report(const fs::path& dir, const std::vector<proc::IfcFurnitureItem>& furniture, std::vector<std::string> notes) {
  // Footprints: the model mesh's extent in its item frame, placed.
  std::map<std::string, std::vector<Eigen::Vector2d>> footprints;
  for (const auto& item : furniture) {
    if (item.mesh.vertices.empty()) continue;
    Eigen::Vector2f lo = item.mesh.vertices.front().head<2>(), hi = lo;
    for (const auto& v : item.mesh.vertices) lo = lo.cwiseMin(v.head<2>()), hi = hi.cwiseMax(v.head<2>());
    auto& polygon = footprints[item.fm_id];
    for (const auto& [x, y] : std::vector<std::pair<float, float>>{{lo.x(), lo.y()}, {hi.x(), lo.y()}, {hi.x(), hi.y()}, {lo.x(), hi.y()}}) {
      polygon.push_back((item.T_world_item * Eigen::Vector3d(x, y, 0.0)).head<2>());
    }
  }
  return eval::write_report(dir, std::move(footprints), std::move(notes));
}

int run_report(const GlobalOptions& global, const ReportOptions& options) {
  (void)global;
  auto furniture = placed_furniture(options.dir, options.fmdb);
  if (!furniture) return fail(furniture.error());
  auto report = write_model_report(options.dir, *furniture, {});
  if (!report) return fail(report.error());
  print_report_summary(fs::path(options.dir) / "report.html", *report);
  return 0;
}

void print_report_summary(const fs::path& file, const eval::Report& report) {
  std::printf("  report        %s (%.2f MB): plan with %zu walls, %zu images; open it in a browser\n", file.c_str(),
              static_cast<double>(report.bytes) / 1e6, report.walls_in_plan, report.images);
}

void print_ifc_summary(const fs::path& file, const proc::IfcExport& ifc) {
  std::error_code ec;
  const auto bytes = fs::file_size(file, ec);
  std::printf("  IFC4          %s (%.1f kB):", file.c_str(), ec ? 0.0 : static_cast<double>(bytes) / 1e3);
  for (const auto& [type, n] : ifc.products) std::printf(" %d %s", n, type.c_str());
  std::printf("\n");
  for (const auto& w : ifc.warnings) std::printf("                ifc: %s\n", w.c_str());
}

}  // namespace tlsbim::app

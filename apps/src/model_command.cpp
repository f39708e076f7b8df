// tlsbim model DIR: the structure stage on a registered cloud.
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/pose_json.hpp"
#include "tlsbim/evaluation/error_maps.hpp"
#include "tlsbim/evaluation/furniture_metrics.hpp"
#include "tlsbim/evaluation/metrics_file.hpp"
#include "tlsbim/evaluation/opening_metrics.hpp"
#include "tlsbim/evaluation/structure_metrics.hpp"
#include "tlsbim/processing/model_io.hpp"
#include "tlsbim/processing/openings.hpp"
#include "tlsbim/processing/regularise.hpp"
#include "tlsbim/processing/structure.hpp"
#include "tlsbim/scene/scene_loader.hpp"

namespace tlsbim::app {
namespace {

namespace fs = std::filesystem;

// What the model stage takes from DIR/poses.json: each registered station's scanner position
// and its station index in the session, and the scans' measured angular step (0 where the file
// has none).
struct RegisteredStations {
  std::vector<Eigen::Vector3d> positions;
  std::vector<int> indices;
  double angular_step_rad = 0.0;
};

Result<RegisteredStations> read_stations(const fs::path& path) {
  auto doc = read_json(path);
  if (!doc) return std::move(doc).error();
  if (!doc->contains("stations") || !(*doc)["stations"].is_array()) {
    return make_error(Errc::invalid_data, path.string() + ": no 'stations' list");
  }
  RegisteredStations out;
  const auto& list = (*doc)["stations"];
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (list[i].contains("registered") && !list[i]["registered"].get<bool>()) continue;
    auto T = pose_from_json(list[i], "T_world_scan", path.string() + " stations[" + std::to_string(i) + "]");
    if (!T) return std::move(T).error();
    out.positions.push_back(T->translation());
    out.indices.push_back(list[i].value("index", static_cast<int>(i)));
  }
  if (const auto data = doc->find("data"); data != doc->end() && data->is_object()) {
    const auto step = data->find("angular_step_deg");
    if (step != data->end() && step->is_number() && step->get<double>() > 0.0) out.angular_step_rad = step->get<double>() * M_PI / 180.0;
  }
  if (out.positions.empty()) return make_error(Errc::invalid_data, path.string() + ": no registered station");
  return out;
}

// The scene to evaluate against: given, or the one the session next to the cloud was
// simulated from (its file, else its name on the scene search path).
std::string scene_of(const fs::path& dir, const std::string& given) {
  if (!given.empty()) return given;
  auto session = read_json(dir / "session" / "session.json");
  if (!session) return "";
  const std::string file = session->value("scene_file", "");
  if (!file.empty() && fs::is_regular_file(file)) return file;
  return session->value("scene", "");
}

// T_truth_model from the anchor station (the first registered one): its pose in poses.json
// and in the ground truth. Identity when either is missing.
Eigen::Isometry3d truth_from_model(const fs::path& dir) {
  auto estimated = read_json(dir / "poses.json");
  auto truth = read_json(dir / "ground_truth" / "poses.json");
  if (!estimated || !truth) return Eigen::Isometry3d::Identity();
  // The anchor (the registration's world frame) by its index in both files.
  const int anchor = estimated->value("anchor", -1);
  const auto find = [anchor](const nlohmann::json& list) -> const nlohmann::json* {
    for (const auto& s : list) {
      if (s.value("index", -2) == anchor) return &s;
    }
    return nullptr;
  };
  const nlohmann::json* est = find((*estimated)["stations"]);
  const nlohmann::json* gt = find((*truth)["stations"]);
  if (est == nullptr || gt == nullptr) return Eigen::Isometry3d::Identity();
  auto T_est = pose_from_json(*est, "T_world_scan", "poses.json");
  auto T_gt = pose_from_json(*gt, "T_world_scan", "ground_truth/poses.json");
  if (T_est && T_gt) return T_gt.value() * T_est->inverse();
  return Eigen::Isometry3d::Identity();
}

}  // namespace

Result<ModelSummary> run_model_stage(const GlobalOptions& global, const fs::path& dir, const std::string& scene_name, const std::string& fm_database) {
  const auto t0 = std::chrono::steady_clock::now();
  auto cloud = read_pcd(dir / "registered.pcd");
  if (!cloud) return std::move(cloud).error();
  auto registered = read_stations(dir / "poses.json");
  if (!registered) return std::move(registered).error();
  const std::vector<Eigen::Vector3d>& stations = registered->positions;
  proc::StructureConfig config;
  config.threads = global.threads;
  auto model = proc::extract_structure(cloud.value(), stations, config);
  if (!model) return Error{model.error().code, (dir / "registered.pcd").string() + ": " + model.error().message};
  const double structure_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  proc::OpeningsConfig openings_config;
  openings_config.threads = global.threads;
  const proc::OpeningsResult openings = proc::find_openings(cloud.value(), stations, *model, openings_config);
  const auto t_regularise = std::chrono::steady_clock::now();
  const proc::RegularisationReport regularised = proc::regularise_openings(*model);
  const double openings_seconds = openings.seconds + std::chrono::duration<double>(std::chrono::steady_clock::now() - t_regularise).count();
  // Furniture: the session's tag reads and the site's FM database (DIR/site.fmdb, or none).
  FurnitureStage furniture;
  const fs::path fm_file = fm_database.empty() ? dir / "site.fmdb" : fs::path(fm_database);
  if (fs::exists(fm_file)) {
    auto stage = run_furniture(dir, fm_file, cloud.value(), *model, stations, registered->indices, registered->angular_step_rad, global.threads);
    if (!stage) return std::move(stage).error();
    furniture = std::move(stage).value();
  }
  nlohmann::json model_doc = proc::to_json(*model);
  model_doc["furniture"] = furniture.json;
  if (Status s = write_json(dir / "model.json", model_doc); !s) return s.error();
  if (Status s = proc::write_model_obj(dir / "model.obj", *model); !s) return s.error();
  const auto t_export = std::chrono::steady_clock::now();
  // The placed furniture with its models' meshes, read once for the IFC and the report.
  auto placed_meshes = placed_furniture(dir, fm_database);
  if (!placed_meshes) return std::move(placed_meshes).error();
  auto ifc = write_model_ifc(dir, dir / "model.ifc", *placed_meshes);
  if (!ifc) return std::move(ifc).error();
  const double export_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_export).count();
  auto opening_images = eval::write_opening_images(dir / "opening_images", *model, openings.images);
  if (!opening_images) return std::move(opening_images).error();
  ModelSummary summary;
  summary.points = cloud->size();
  summary.rooms = model->rooms.size();
  for (const auto& w : model->walls) {
    if (w.observed) ++summary.walls;
    else ++summary.unobserved_walls;
  }
  summary.columns = model->columns.size();
  summary.volumetric_walls = model->volumetric_walls.size();
  summary.notes = model->notes;
  summary.seconds = structure_seconds;
  summary.openings = model->openings.size();
  for (const auto& o : model->openings) {
    summary.doors += o.type == proc::Opening::Type::door;
    summary.windows += o.type == proc::Opening::Type::window;
    summary.passages += o.type == proc::Opening::Type::passage;
  }
  summary.openings_seconds = openings_seconds;
  summary.furniture_tagged = furniture.result.placed.size() + furniture.result.not_found.size();
  summary.furniture_placed = furniture.result.placed.size();
  summary.furniture_not_found = furniture.result.not_found.size();
  summary.unknown_tags = furniture.unknown_tags.size();
  summary.moved = furniture.moved;
  summary.gone = furniture.gone;
  summary.furniture_seconds = furniture.result.seconds;
  for (const auto& n : furniture.notes) summary.notes.push_back(n);
  summary.constraints_applied = regularised.applied.size();
  summary.constraints_dropped = regularised.dropped.size();
  summary.ifc_file = dir / "model.ifc";
  summary.ifc = std::move(ifc).value();
  summary.ifc.step.clear();
  summary.export_seconds = export_seconds;

  const std::string name = scene_of(dir, scene_name);
  if (!name.empty()) {
    auto path = sim::find_scene(name);
    auto scene = path ? sim::load_scene(path.value()) : Result<sim::Scene>(path.error());
    if (!scene) {
      spdlog::warn("no metrics: scene '{}': {}", name, scene.error().message);
    } else {
      // The registered world is the anchor station's frame as the robot believed it; lay it
      // over the true world through that station's true pose (DIR/ground_truth/poses.json).
      const Eigen::Isometry3d T_truth_model = truth_from_model(dir);
      const eval::StructureMetrics m = eval::evaluate_structure(proc::transformed(*model, T_truth_model), *scene);
      const fs::path metrics = dir / "metrics.json";
      const eval::OpeningMetrics om = eval::evaluate_openings(proc::transformed(*model, T_truth_model), *scene);
      for (const auto& [block, value] : {std::pair{"rooms", eval::rooms_block(m)}, std::pair{"walls", eval::walls_block(m)},
                                         std::pair{"columns", eval::columns_block(m)}, std::pair{"openings", eval::openings_block(om)}}) {
        if (Status s = eval::update_metrics(metrics, scene->name, block, value); !s) return s.error();
      }
      if (Status s = eval::record_stage_time(metrics, "structure", summary.seconds); !s) return s.error();
      if (Status s = eval::record_stage_time(metrics, "openings", summary.openings_seconds); !s) return s.error();
      if (Status s = eval::record_stage_time(metrics, "export", summary.export_seconds); !s) return s.error();
      if (!furniture.result.placed.empty() || !furniture.result.not_found.empty()) {
        std::vector<eval::PlacedItem> placed;
        for (const auto& p : furniture.result.placed) placed.push_back({p.fm_id, T_truth_model * p.T_world_item});
        const eval::FurnitureMetrics fm = eval::evaluate_furniture(placed, *scene);
        if (Status s = eval::update_metrics(metrics, scene->name, "furniture", eval::furniture_block(fm)); !s) return s.error();
        if (Status s = eval::record_stage_time(metrics, "furniture", summary.furniture_seconds); !s) return s.error();
        summary.furniture_evaluated = true;
        summary.gt_furniture = fm.gt;
        summary.matched_furniture = fm.matched;
        summary.missed_furniture = fm.missed;
        summary.false_furniture = fm.false_positive;
        summary.d_cm = fm.d_cm_mean;
        summary.p_pct = fm.p_pct_mean;
        summary.mu_deg = fm.mu_deg_mean;
        summary.t_cm = fm.t_cm_mean;
        for (const auto& r : fm.rows) {
          char line[160];
          std::snprintf(line, sizeof line, "%-5s %-8s d %5.2f cm  P %5.1f %%  mu %5.2f deg  t %5.2f cm", r.fm_id.c_str(), r.cls.c_str(), r.d_cm, r.p_pct, r.mu_deg, r.t_cm);
          summary.furniture_rows.emplace_back(line);
        }
      }
      summary.gt_openings = om.gt;
      summary.matched_openings = om.matched;
      summary.missed_openings = om.missed;
      summary.false_openings = om.false_positive;
      summary.dc_cm = om.dc_cm_mean;
      summary.opening_dh_cm = om.dh_cm_mean;
      summary.opening_dw_cm = om.dw_cm_mean;
      for (const auto& r : om.rows) {
        char line[200];
        std::snprintf(line, sizeof line, "%-4s %-7s %-6s as %-4s %-7s %-6s  d_c %5.2f cm  d_h %5.2f cm  d_w %5.2f cm", r.gt.c_str(),
                      r.gt_type.c_str(), r.gt_state.c_str(), r.model.c_str(), r.type.c_str(), r.state.c_str(), r.dc_cm, r.dh_cm, r.dw_cm);
        summary.opening_rows.emplace_back(line);
      }
      for (const auto& id : om.missed_ids) summary.opening_rows.push_back(id + "  missed");
      for (const auto& id : om.false_ids) summary.opening_rows.push_back(id + "  false (no true opening there)");
      eval::ErrorMapOptions map_options;
      map_options.threads = global.threads;
      auto maps = eval::write_error_maps(dir / "error_maps", *model, cloud.value(), map_options);
      if (!maps) return std::move(maps).error();
      summary.evaluated = true;
      summary.gt_walls = m.walls.gt;
      summary.matched_walls = m.walls.matched;
      summary.missed_walls = m.walls.missed;
      summary.false_walls = m.walls.false_positive;
      summary.gt_rooms = m.rooms.gt;
      summary.matched_rooms = m.rooms.matched;
      summary.gt_columns = m.columns.gt;
      summary.matched_columns = m.columns.matched;
      summary.false_columns = m.columns.false_positive;
      summary.delta_cm = m.delta_cm_mean;
      summary.alpha_deg = m.alpha_deg_mean;
      summary.dh_cm = m.dh_cm_mean;
      summary.dw_cm = m.dw_cm_mean;
    }
  }
  // Last, as it shows what every stage wrote.
  auto report = write_model_report(dir, *placed_meshes, summary.ifc.warnings);
  if (!report) return std::move(report).error();
  summary.report_file = dir / "report.html";
  summary.report = std::move(report).value();
  summary.report.html.clear();
  return summary;
}

void print_model_summary(const ModelSummary& s) {
  std::printf("  structure     %zu rooms, %zu walls, %zu columns, %zu volumetric walls from %zu points in %.2f s\n", s.rooms, s.walls,
              s.columns, s.volumetric_walls, s.points, s.seconds);
  if (s.unobserved_walls > 0) {
    std::printf("                %zu stretches of the outline are unobserved boundaries where the data ends, not walls\n", s.unobserved_walls);
  }
  for (const auto& n : s.notes) std::printf("                note: %s\n", n.c_str());
  std::printf("  openings      %zu found (%zu doors, %zu windows, %zu passages) in %.2f s; regularised by %zu constraints (%zu dropped)\n",
              s.openings, s.doors, s.windows, s.passages, s.openings_seconds, s.constraints_applied, s.constraints_dropped);
  if (s.furniture_tagged > 0 || s.unknown_tags > 0) {
    std::printf("  furniture     %zu of %zu tagged items placed in %.2f s, %zu tags without a record; moved since the last run: %zu, not seen: %zu\n",
                s.furniture_placed, s.furniture_tagged, s.furniture_seconds, s.unknown_tags, s.moved.size(), s.gone.size());
  }
  if (!s.ifc_file.empty()) print_ifc_summary(s.ifc_file, s.ifc);
  if (!s.report_file.empty()) print_report_summary(s.report_file, s.report);
  if (!s.evaluated) return;
  std::printf("  vs truth      rooms %zu/%zu, walls %zu/%zu matched (%zu missed, %zu false), columns %zu/%zu (%zu false)\n",
              s.matched_rooms, s.gt_rooms, s.matched_walls, s.gt_walls, s.missed_walls, s.false_walls, s.matched_columns,
              s.gt_columns, s.false_columns);
  std::printf("  wall means    delta %.2f cm   alpha %.2f deg   d_h %.2f cm   d_w %.2f cm\n", s.delta_cm, s.alpha_deg, s.dh_cm, s.dw_cm);
  std::printf("  paper Table 2 delta 0.84 cm   alpha 0.77 deg   d_h 0.80 cm   d_w 1.29 cm\n");
  std::printf("  vs truth      openings %zu/%zu matched (%zu missed, %zu false)\n", s.matched_openings, s.gt_openings,
              s.missed_openings, s.false_openings);
  for (const auto& row : s.opening_rows) std::printf("                %s\n", row.c_str());
  std::printf("  opening means d_c %.2f cm   d_h %.2f cm   d_w %.2f cm\n", s.dc_cm, s.opening_dh_cm, s.opening_dw_cm);
  std::printf("  paper Table 3 d_c 14.54 cm  d_h 0.67 cm   d_w 30.00 cm  (doors 0.78 / 1.07 cm, the curtained window 41.76 cm)\n");
  if (!s.furniture_evaluated) return;
  std::printf("  vs truth      furniture %zu/%zu matched (%zu missed, %zu false)\n", s.matched_furniture, s.gt_furniture, s.missed_furniture,
              s.false_furniture);
  for (const auto& row : s.furniture_rows) std::printf("                %s\n", row.c_str());
  std::printf("  furniture     d %.2f cm   P %.1f %%   mu %.2f deg   t %.2f cm\n", s.d_cm, s.p_pct, s.mu_deg, s.t_cm);
  std::printf("  paper Table 4 d 1.45 cm   P 87.5 %%   mu 4.43 deg   t 1.56 cm  (living room, three configurations)\n");
}

int run_model(const GlobalOptions& global, const ModelOptions& options) {
  auto summary = run_model_stage(global, options.dir, options.scene, options.fmdb);
  if (!summary) return fail(summary.error());
  std::printf("tlsbim model: %s\n", options.dir.c_str());
  print_model_summary(summary.value());
  return 0;
}

}  // namespace tlsbim::app

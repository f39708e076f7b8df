// report.html (docs/report.md): one self-contained page a survey client reads — the plan, the
// per-wall error maps (the paper's Fig. 18) and opening images (Fig. 8, 19), the paper's tables
// beside ours, registration per station, timings, the inventory, and what was not found.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"

namespace tlsbim::eval {

struct ReportImage {
  std::string name;     // e.g. the wall's id
  std::string caption;
  std::string png;      // the file's bytes
};

struct ReportInputs {
  std::string title;
  nlohmann::json model;      // model.json
  nlohmann::json metrics;    // metrics.json, or null without ground truth
  nlohmann::json poses;      // poses.json: the stations
  nlohmann::json session;    // session.json: the stations' tag reads, or null
  nlohmann::json inventory;  // inventory.json, or null
  std::map<std::string, std::vector<Eigen::Vector2d>> furniture_footprints;  // FM id -> world polygon
  std::vector<ReportImage> error_maps, opening_images;
  std::string error_map_legend;
  std::vector<std::string> extra_notes;  // e.g. the IFC export's warnings
  int image_max_width = 480;             // images are scaled down to this and stored as JPEG
};

struct Report {
  std::string html;
  std::size_t walls_in_plan = 0, images = 0;
  std::size_t bytes = 0;  // of html, kept when the text is dropped
};

Result<Report> render_report(const ReportInputs& inputs);

// Reads DIR/model.json, metrics.json, poses.json, session/session.json, inventory.json,
// error_maps/ and opening_images/ (what exists) and writes DIR/report.html.
Result<Report> write_report(const std::filesystem::path& dir, std::map<std::string, std::vector<Eigen::Vector2d>> furniture_footprints = {},
                            std::vector<std::string> extra_notes = {});

}  // namespace tlsbim::eval

// The tlsbim subcommands. Each returns the process exit code; errors are printed as one
// line "tlsbim: error: <reason>" on stderr.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/acquisition/station_config.hpp"
#include "tlsbim/common/error.hpp"
#include "tlsbim/fmdb/exchange.hpp"
#include "tlsbim/furniture/recognise.hpp"
#include "tlsbim/evaluation/report.hpp"
#include "tlsbim/processing/ifc_export.hpp"
#include <nlohmann/json.hpp>
#include "tlsbim/scene/scene.hpp"

namespace tlsbim::app {

struct GlobalOptions {
  bool quiet = false;
  bool verbose = false;
  int threads = 0;  // 0 = all cores
};

struct SimulateScanOptions {
  std::string scene = "living-room";
  std::string scanner_profile;     // replaces the scene's scanner profile (scanner_profiles.hpp)
  std::string at;  // "x,y,z[,yaw_deg]"
  std::string out;
  std::optional<std::uint64_t> seed;
  std::optional<double> step_deg;  // overrides the scene's horizontal and vertical step
};

struct DemoOptions {
  std::string scene = "living-room";
  std::string scanner_profile;
  std::string out;  // default: tlsbim-demo-<scene>
  std::optional<std::uint64_t> seed;
  bool overwrite = false;
  std::optional<double> step_deg;
  // Given: the simulators and drivers run on the host's clock, the robot this many times
  // faster, over the hub's socket bus. Not given: all on one virtual clock (deterministic:
  // the same seed gives the same session), unless a CAN fault needs the socket bus.
  std::optional<double> time_scale;
  std::vector<std::string> faults;   // "device.key[=value]", as for tlsbim sim
};

struct ScanOptions {
  std::string config;  // station config YAML
  std::string out;     // session directory
  bool resume = false;
};

struct RegisterOptions {
  std::string session;          // session directory
  std::string out;              // default: the session's parent directory
  std::string truth;            // default: SESSION/../ground_truth/poses.json when present
  double voxel_size = 0.0;      // registered.pcd grid, m; 0 = reg::RegistrationConfig's default
};

// What the registration stage did, for the command's and the demo's summaries.
struct RegistrationSummary {
  std::size_t stations = 0, registered = 0, unverified = 0, edges = 0, dropped_edges = 0, cloud_points = 0;
  std::filesystem::path cloud_path, poses_path;
  bool evaluated = false;  // ground truth was found and metrics.json's block written
  double rot_err_deg_max = 0.0, trans_err_mm_max = 0.0, rot_err_deg_mean = 0.0, trans_err_mm_mean = 0.0;
  double seconds = 0.0;
};

// Registers session_dir into out_dir: registered.pcd, poses.json, and with an existing
// truth_file the "registration" block and stage time of out_dir/metrics.json.
Result<RegistrationSummary> run_registration_stage(const GlobalOptions& global, const std::filesystem::path& session_dir,
                                                   const std::filesystem::path& out_dir, const std::filesystem::path& truth_file,
                                                   double voxel_size);

struct ModelOptions {
  std::string dir;    // holds registered.pcd and poses.json
  std::string fmdb;   // the FM database; default DIR/site.fmdb when there
  std::string scene;  // ground truth for metrics.json; default: the scene of DIR/session/session.json
};

// What the structure stage found, for the command's and the demo's summaries.
struct ModelSummary {
  std::size_t rooms = 0, walls = 0, columns = 0, volumetric_walls = 0, points = 0;
  std::vector<std::string> notes;
  bool evaluated = false;
  std::size_t unobserved_walls = 0;  // outline closed where the data ends
  std::size_t gt_walls = 0, matched_walls = 0, missed_walls = 0, false_walls = 0;
  std::size_t gt_rooms = 0, matched_rooms = 0, gt_columns = 0, matched_columns = 0, false_columns = 0;
  double delta_cm = 0.0, alpha_deg = 0.0, dh_cm = 0.0, dw_cm = 0.0;
  double seconds = 0.0;
  std::size_t openings = 0, doors = 0, windows = 0, passages = 0;
  double openings_seconds = 0.0;
  std::size_t constraints_applied = 0, constraints_dropped = 0;
  std::size_t gt_openings = 0, matched_openings = 0, missed_openings = 0, false_openings = 0;
  double dc_cm = 0.0, opening_dh_cm = 0.0, opening_dw_cm = 0.0;
  std::vector<std::string> opening_rows;  // per matched opening, for the table beside the paper's
  std::size_t furniture_tagged = 0, furniture_placed = 0, furniture_not_found = 0, unknown_tags = 0;
  std::vector<std::string> moved, gone;
  double furniture_seconds = 0.0;
  bool furniture_evaluated = false;
  std::size_t gt_furniture = 0, matched_furniture = 0, missed_furniture = 0, false_furniture = 0;
  double d_cm = 0.0, p_pct = 0.0, mu_deg = 0.0, t_cm = 0.0;
  std::vector<std::string> furniture_rows;
  std::filesystem::path ifc_file, report_file;
  proc::IfcExport ifc;  // its step text is dropped once written
  double export_seconds = 0.0;
  eval::Report report;  // its html is dropped once written
};

// Models DIR/registered.pcd (stations from DIR/poses.json) into DIR/model.json and
// DIR/model.obj; with a known scene also DIR/metrics.json's structure blocks and DIR/error_maps/.
Result<ModelSummary> run_model_stage(const GlobalOptions& global, const std::filesystem::path& dir, const std::string& scene,
                                     const std::string& fm_database = "");

// Prints the wall metrics beside the paper's Table 2 means.
void print_model_summary(const ModelSummary& summary);

struct SimOptions {
  std::string scene = "living-room";
  std::string scanner_profile;
  std::vector<std::string> faults;  // "device.key[=value]"
  std::string dir;                  // where the CAN bus socket lives; default a fresh temp folder
  double time_scale = 1.0;          // robot simulation seconds per wall second
  double duration_s = 0.0;          // 0: until SIGINT/SIGTERM
};

int run_sim(const GlobalOptions& global, const SimOptions& options);
int run_scan(const GlobalOptions& global, const ScanOptions& options);

int run_scenes(const GlobalOptions& global);
int run_check_scene(const GlobalOptions& global, const std::string& file);
int run_simulate_scan(const GlobalOptions& global, const SimulateScanOptions& options);
int run_demo(const GlobalOptions& global, const DemoOptions& options);
int run_register(const GlobalOptions& global, const RegisterOptions& options);
int run_model(const GlobalOptions& global, const ModelOptions& options);

// The command line's say over the simulated scanner: a profile replaces the scene's
// (sim::apply_scanner_profile), then --step overrides its angular steps.
Status apply_scanner_options(sim::Scene& scene, const std::string& profile, std::optional<double> step_deg);

struct ImportOptions {
  std::vector<std::string> scans;  // scan files
  std::string out;                 // the new session directory
  std::string units = "m";         // m, mm, cm, ft, in
  std::string prior = "file";      // file or identity
};

struct ExportOptions {
  std::string dir;      // holds poses.json (tlsbim register's output) or model.json (tlsbim model's)
  std::string session;  // default: DIR/session
  std::string ifc;      // directory for model.ifc
  std::string fmdb;     // the FM database with the furniture meshes; default DIR/site.fmdb
  std::string e57;      // directory for registered.e57
  std::string ply;      // directory for station_NNN.ply (world frame) and registered.ply
};

// The furniture stage's outcome (apps/src/furniture_stage.cpp).
struct FurnitureStage {
  furn::FurnitureResult result;
  std::vector<std::string> unknown_tags, moved, gone, notes;
  std::int64_t run = 0;
  nlohmann::json json = nlohmann::json::array();  // model.json "furniture"
  nlohmann::json report;                          // DIR/inventory.json
};

// Tag reads of DIR/session, the FM database `fm_file`, the recognisers, the run recorded in
// the database and DIR/inventory.json. `station_indices`: the session index of each station;
// `angular_step_rad`: the scans' angular step (0 = unknown).
Result<FurnitureStage> run_furniture(const std::filesystem::path& dir, const std::filesystem::path& fm_file, const PointCloud& cloud_world,
                                     const proc::BuildingModel& model, const std::vector<Eigen::Vector3d>& stations,
                                     const std::vector<int>& station_indices, double angular_step_rad, int threads);

struct FmdbOptions {
  std::string action;  // init | import | list | show | export
  std::string db;      // the database file
  std::string file;    // import / export: the CSV or JSON file; show: the FM id or tag
  std::string room;    // list: only this room's items
};

int run_fmdb(const GlobalOptions& global, const FmdbOptions& options);
// The FM records a simulated site's scene implies: its catalog's models in use, its furniture.
fmdb::Exchange fm_records_of(const sim::Scene& scene);

// DIR/model.json (and the furniture models' meshes from the FM database, default
// DIR/site.fmdb) as IFC4 into out_file (apps/src/ifc_stage.cpp, docs/ifc.md).
Result<proc::IfcExport> write_model_ifc(const std::filesystem::path& dir, const std::filesystem::path& out_file,
                                        const std::string& fm_database = "");
// The same with the furniture already gathered (placed_furniture), so a stage reads it once.
Result<proc::IfcExport> write_model_ifc(const std::filesystem::path& dir, const std::filesystem::path& out_file,
                                        const std::vector<proc::IfcFurnitureItem>& furniture);
// The furniture of DIR/model.json with the meshes of its FM models.
Result<std::vector<proc::IfcFurnitureItem>> placed_furniture(const std::filesystem::path& dir, const std::string& fm_database = "");
// DIR/report.html from DIR's files (evaluation/report.hpp) and the placed furniture (for its
// footprints); `notes` join the model's.
Result<eval::Report> write_model_report(const std::filesystem::path& dir, const std::vector<proc::IfcFurnitureItem>& furniture,
                                        std::vector<std::string> notes);
void print_report_summary(const std::filesystem::path& file, const eval::Report& report);
struct ReportOptions {
  std::string dir;   // holds model.json (tlsbim model's output)
  std::string fmdb;  // default DIR/site.fmdb
};
int run_report(const GlobalOptions& global, const ReportOptions& options);
// "  IFC  <file>: n walls, ..." and the export's warnings.
void print_ifc_summary(const std::filesystem::path& file, const proc::IfcExport& ifc);

int run_import(const GlobalOptions& global, const ImportOptions& options);
int run_export(const GlobalOptions& global, const ExportOptions& options);

// Prints "tlsbim: error: <message>" and returns exit code 1.
int fail(const Error& error);
int fail(const std::string& message);

}  // namespace tlsbim::app

// tlsbim: the station's command-line program. Exceptions stop here.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <exception>

#include "commands.hpp"
#include "tlsbim/common/log.hpp"

int main(int argc, char** argv) {
  using namespace tlsbim::app;
  CLI::App app{"tlsbim: laser scanning + RFID to a semantic building model (Valero, Adan & Bosche)"};
  app.require_subcommand(1);
  app.fallthrough();  // global flags also after the subcommand: `tlsbim demo --quiet`
  GlobalOptions global;
  app.add_flag("-q,--quiet", global.quiet, "Only warnings and errors; no progress bar");
  app.add_flag("-v,--verbose", global.verbose, "Debug messages");
  app.add_option("-j,--threads", global.threads, "Worker threads (0 = all cores)")->check(CLI::NonNegativeNumber);

  auto* scenes = app.add_subcommand("scenes", "List the built-in scenes");

  std::string check_file;
  auto* check = app.add_subcommand("check-scene", "Validate a scene file and summarise it");
  check->add_option("file", check_file, "Scene name or path to a .yaml file")->required();

  SimulateScanOptions scan;
  auto* simulate = app.add_subcommand("simulate-scan", "Ray-cast one TLS scan of a scene into a PCD file (scanner frame)");
  simulate->add_option("--scene", scan.scene, "Scene name or .yaml path")->capture_default_str();
  simulate->add_option("--at", scan.at, "Optical centre x,y,z in world metres, optional yaw in degrees: x,y,z[,yaw_deg]")->required();
  simulate->add_option("--out", scan.out, "Output .pcd file")->required();
  simulate->add_option("--seed", scan.seed, "Random seed (default: the scene's)");
  simulate->add_option("--scanner-profile", scan.scanner_profile, "Scanner profile: default, dense, sparse, noisy, rough (default: the scene's)");
  simulate->add_option("--step", scan.step_deg, "Angular step in degrees, horizontal and vertical (default: the scene's scanner)")
      ->check(CLI::Range(0.01, 45.0));

  DemoOptions demo;
  auto* demo_cmd = app.add_subcommand("demo", "Run a simulated scanning session of a scene end to end");
  demo_cmd->add_option("--scene", demo.scene, "Scene name or .yaml path")->capture_default_str();
  demo_cmd->add_option("--out", demo.out, "Output directory (default: tlsbim-demo-<scene>)");
  demo_cmd->add_option("--seed", demo.seed, "Random seed (default: the scene's)");
  demo_cmd->add_option("--scanner-profile", demo.scanner_profile, "Scanner profile: default, dense, sparse, noisy, rough (default: the scene's)");
  demo_cmd->add_option("--step", demo.step_deg, "Angular step in degrees, horizontal and vertical (default: the scene's scanner)")
      ->check(CLI::Range(0.01, 45.0));
  demo_cmd->add_flag("--overwrite", demo.overwrite, "Replace a session already stored in the output directory");
  demo_cmd->add_option("--time-scale", demo.time_scale,
                       "Run on the wall clock, the robot this many times faster (default: one virtual clock, the same seed giving the same session)")
      ->check(CLI::Range(0.1, 100.0));
  demo_cmd->add_option("--fault", demo.faults, "Inject a device fault, device.key[=value] (repeatable; see docs/cli/sim.md)");

  ScanOptions scan_session;
  auto* scan_cmd = app.add_subcommand("scan", "Run a scanning session through the devices of a station config");
  scan_cmd->add_option("--config", scan_session.config, "Station config (YAML; the output of tlsbim sim is one)")->required();
  scan_cmd->add_option("--out", scan_session.out, "Session directory")->required();
  scan_cmd->add_flag("--resume", scan_session.resume, "Continue an interrupted session at its first unfinished step");

  RegisterOptions reg;
  auto* register_cmd = app.add_subcommand("register", "Register a session's scans: registered.pcd and poses.json (ICP + pose graph)");
  register_cmd->add_option("session", reg.session, "Session directory (holding session.json)")->required()->check(CLI::ExistingDirectory);
  register_cmd->add_option("--out", reg.out, "Output directory (default: the session's parent directory)");
  register_cmd->add_option("--truth", reg.truth, "Ground-truth poses.json (default: SESSION/../ground_truth/poses.json when present)");
  register_cmd->add_option("--voxel", reg.voxel_size, "Voxel size of registered.pcd in metres (default 0.004)")->check(CLI::Range(0.0005, 1.0));

  ModelOptions model;
  auto* model_cmd = app.add_subcommand("model", "Model the room structure of DIR/registered.pcd: model.json, model.obj (and metrics.json)");
  model_cmd->add_option("dir", model.dir, "Directory holding registered.pcd and poses.json")->required()->check(CLI::ExistingDirectory);
  model_cmd->add_option("--scene", model.scene, "Scene for the ground truth (default: the one named in DIR/session/session.json)");
  model_cmd->add_option("--fmdb", model.fmdb, "The site's FM database for the furniture (default: DIR/site.fmdb when there)");

  ImportOptions import_options;
  auto* import_cmd = app.add_subcommand("import", "Scan files (PCD, PLY, PTX, XYZ, E57) into a session that register and model take");
  import_cmd->add_option("scans", import_options.scans, "Scan files; one station per scan (an E57 or PTX file may hold several)")->required();
  import_cmd->add_option("--out", import_options.out, "The new session directory")->required();
  import_cmd->add_option("--units", import_options.units, "The files' length unit: m, mm, cm, ft, in")->capture_default_str();
  import_cmd->add_option("--prior", import_options.prior, "Station priors: file (the file's pose where it has one) or identity")->capture_default_str();

  ExportOptions export_options;
  auto* export_cmd = app.add_subcommand("export", "The model as IFC4; the registered scans as E57 (pose per scan) and PLY (world frame)");
  export_cmd->add_option("dir", export_options.dir, "Directory holding model.json (tlsbim model's output) and/or poses.json (tlsbim register's)")->required()->check(CLI::ExistingDirectory);
  export_cmd->add_option("--ifc", export_options.ifc, "Write model.ifc (IFC4) here, from DIR/model.json");
  export_cmd->add_option("--fmdb", export_options.fmdb, "FM database with the furniture models' meshes (default: DIR/site.fmdb)");
  export_cmd->add_option("--session", export_options.session, "Session directory (default: DIR/session)");
  export_cmd->add_option("--e57", export_options.e57, "Write DIR/registered.e57 here");
  export_cmd->add_option("--ply", export_options.ply, "Write station_NNN.ply and registered.ply here");

  ReportOptions report_options;
  auto* report_cmd = app.add_subcommand("report", "Regenerate DIR/report.html from DIR's model.json, metrics.json, poses.json, session and images");
  report_cmd->add_option("dir", report_options.dir, "Directory holding model.json (tlsbim model's output)")->required()->check(CLI::ExistingDirectory);
  report_cmd->add_option("--fmdb", report_options.fmdb, "FM database with the furniture models (default: DIR/site.fmdb)");

  FmdbOptions fmdb_options;
  auto* fmdb_cmd = app.add_subcommand("fmdb", "The FM database: init, import (CSV or JSON), list, show, export");
  fmdb_cmd->add_option("action", fmdb_options.action, "init | import | list | show | export")->required()->check(CLI::IsMember({"init", "import", "list", "show", "export"}));
  fmdb_cmd->add_option("db", fmdb_options.db, "The database file (e.g. site.fmdb)")->required();
  fmdb_cmd->add_option("file", fmdb_options.file, "import/export: the .csv (items) or .json (models and items) file; show: the FM id or tag");
  fmdb_cmd->add_option("--room", fmdb_options.room, "list: only the items recorded in this room");

  SimOptions sim_options;
  auto* sim_cmd = app.add_subcommand("sim", "Run the scene's device simulators on real endpoints and print them as YAML");
  sim_cmd->add_option("--scene", sim_options.scene, "Scene name or .yaml path")->capture_default_str();
  sim_cmd->add_option("--scanner-profile", sim_options.scanner_profile, "Scanner profile: default, dense, sparse, noisy, rough (default: the scene's)");
  sim_cmd->add_option("--fault", sim_options.faults, "Inject a fault, device.key[=value] (repeatable; see docs/cli/sim.md)");
  sim_cmd->add_option("--dir", sim_options.dir, "Folder for the CAN bus socket (default: a new temporary folder)");
  sim_cmd->add_option("--time-scale", sim_options.time_scale, "Robot simulation seconds per wall second")->check(CLI::Range(0.1, 100.0));
  sim_cmd->add_option("--duration", sim_options.duration_s, "Stop after this many seconds (default: run until Ctrl-C)")->check(CLI::NonNegativeNumber);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // An unknown command is named as such, not reported as a missing one.
    for (int i = 1; i < argc; ++i) {
      const std::string word = argv[i];
      if (word.empty() || word[0] == '-') {
        if (word == "-j" || word == "--threads") ++i;
        continue;
      }
      const auto subcommands = app.get_subcommands([](const CLI::App*) { return true; });
      const bool known_word = std::any_of(subcommands.begin(), subcommands.end(), [&](const CLI::App* sub) { return sub->get_name() == word; });
      if (!known_word) {
        std::string known;
        for (const auto* sub : subcommands) known += (known.empty() ? "" : ", ") + sub->get_name();
        std::fprintf(stderr, "tlsbim: error: unknown command '%s' (commands: %s)\n", word.c_str(), known.c_str());
        return 1;
      }
      break;
    }
    return app.exit(e);
  }

  try {
    tlsbim::init_logging({global.quiet, global.verbose});
    if (*scenes) return run_scenes(global);
    if (*check) return run_check_scene(global, check_file);
    if (*simulate) return run_simulate_scan(global, scan);
    if (*demo_cmd) return run_demo(global, demo);
    if (*scan_cmd) return run_scan(global, scan_session);
    if (*register_cmd) return run_register(global, reg);
    if (*model_cmd) return run_model(global, model);
    if (*sim_cmd) return run_sim(global, sim_options);
    if (*import_cmd) return run_import(global, import_options);
    if (*export_cmd) return run_export(global, export_options);
    if (*report_cmd) return run_report(global, report_options);
    if (*fmdb_cmd) return run_fmdb(global, fmdb_options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tlsbim: error: %s\n", e.what());
    return 2;
  }
  return 1;
}

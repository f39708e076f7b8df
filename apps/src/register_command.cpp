// tlsbim register SESSION [--out DIR]: the registration stage from a session directory to
// DIR/registered.pcd and DIR/poses.json (docs/registration.md); with ground truth next to
// the session, also the "registration" block of DIR/metrics.json.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include "commands.hpp"
#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/evaluation/metrics_file.hpp"
#include "tlsbim/evaluation/registration_metrics.hpp"
#include "tlsbim/registration/poses_file.hpp"
#include "tlsbim/registration/register_session.hpp"

namespace tlsbim::app {
namespace {

namespace fs = std::filesystem;

Result<eval::RegistrationMetrics> evaluate(const fs::path& truth_file, const reg::SessionRegistration& registration) {
  auto truth = eval::read_station_poses(truth_file);
  if (!truth) return std::move(truth).error();
  std::vector<Pose> T_world_scan_true;
  for (std::size_t k = 0; k < truth->size(); ++k) {
    if (!(*truth)[k]) return make_error(Errc::invalid_data, truth_file.string() + ": station " + std::to_string(k) + " has no pose");
    T_world_scan_true.push_back(*(*truth)[k]);
  }
  std::vector<std::optional<Pose>> estimated(T_world_scan_true.size());
  for (const reg::StationResult& s : registration.stations) {
    if (s.index < 0 || static_cast<std::size_t>(s.index) >= estimated.size()) {
      return make_error(Errc::invalid_data, truth_file.string() + ": no true pose for station " + std::to_string(s.index));
    }
    if (s.registered) estimated[static_cast<std::size_t>(s.index)] = s.T_world_scan;
  }
  return eval::evaluate_registration(estimated, T_world_scan_true, registration.anchor);
}

}  // namespace

Result<RegistrationSummary> run_registration_stage(const GlobalOptions& global, const fs::path& session_dir, const fs::path& out_dir,
                                                   const fs::path& truth_file, double voxel_size) {
  reg::keep_large_blocks_in_heap();
  reg::RegistrationConfig config;
  config.threads = global.threads;
  if (voxel_size > 0.0) config.merge_voxel_m = voxel_size;
  const auto t0 = std::chrono::steady_clock::now();
  auto manifest = acq::read_session(session_dir);
  if (!manifest) return std::move(manifest).error();
  // Failed stations have no scan (or an unusable one): they are reported, not registered.
  std::vector<acq::StationRecord> records;
  for (const acq::StationRecord& r : manifest->stations) {
    if (r.status == "done" && !r.scan_file.empty()) records.push_back(r);
    else spdlog::warn("station {} is skipped: it failed during acquisition ({})", r.index, r.failure);
  }
  if (records.empty()) return make_error(Errc::invalid_data, (session_dir / "session.json").string() + ": no scanned stations");
  if (Status s = ensure_directory(out_dir); !s) return s.error();

  std::vector<reg::StationInput> inputs;
  for (const acq::StationRecord& r : records) {
    inputs.push_back({r.index, r.T_world_scan_odometry, "station " + std::to_string(r.index) + " (" + r.scan_file + ")", r.inclination});
  }
  const fs::path dir = session_dir;
  // Each scan is read once: registration keeps its points on the merge grid.
  const reg::ScanLoader load = [&dir, &records](std::size_t k) { return read_pcd(dir / records[k].scan_file); };

  ProgressOptions progress;
  progress.quiet = global.quiet;
  auto registration = reg::register_stations(inputs, load, config, progress);
  if (!registration) return std::move(registration).error();
  for (const std::string& note : registration->notes) spdlog::warn("registration: {}", note);
  for (const reg::StationResult& s : registration->stations) {
    if (s.placed && !s.registered) {
      spdlog::warn("{} is placed but not verified, and left out of registered.pcd: {}", s.name, s.reason);
    } else if (!s.registered) {
      spdlog::warn("{} is not registered: {}", s.name, s.reason);
    }
  }
  if (registration->registered_count() == 0) {
    std::string why = registration->stations.front().reason;
    for (const auto& s : registration->stations) {
      if (!s.reason.empty()) {
        why = s.reason;
        break;
      }
    }
    return make_error(Errc::invalid_data, (session_dir / "session.json").string() + ": no station could be registered (" + why + ")");
  }
  if (registration->registered_count() == 1 && registration->stations.size() > 1) {
    spdlog::warn("only the anchor station {} is registered: the model will show what one scan saw", registration->anchor);
  }

  RegistrationSummary summary;
  summary.stations = registration->stations.size();
  summary.registered = registration->registered_count();
  summary.edges = registration->edges.size();
  summary.dropped_edges = static_cast<std::size_t>(
      std::count_if(registration->edges.begin(), registration->edges.end(), [](const reg::EdgeResult& e) { return !e.residual.kept; }));
  summary.cloud_path = out_dir / "registered.pcd";
  summary.poses_path = out_dir / "poses.json";

  const auto t_merge = std::chrono::steady_clock::now();
  if (!(voxel_size > 0.0)) voxel_size = registration->thresholds.merge_voxel_m;
  summary.unverified = registration->placed_count() - registration->registered_count();
  auto cloud = reg::merge_registered(*registration, load, voxel_size, progress, global.threads);
  if (!cloud) return std::move(cloud).error();
  summary.cloud_points = cloud->size();
  const auto t_write = std::chrono::steady_clock::now();
  if (Status s = write_pcd(summary.cloud_path, *cloud); !s) return s.error();
  spdlog::debug("registration: merged in {:.3f} s, {} written in {:.3f} s", std::chrono::duration<double>(t_write - t_merge).count(),
                summary.cloud_path.string(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t_write).count());
  if (Status s = reg::write_poses(summary.poses_path, *registration, manifest->scene, voxel_size); !s) return s.error();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const fs::path metrics = out_dir / "metrics.json";
  if (!truth_file.empty() && fs::exists(truth_file)) {
    auto m = evaluate(truth_file, *registration);
    if (!m) return std::move(m).error();
    summary.evaluated = true;
    summary.rot_err_deg_max = m->rot_err_deg_max;
    summary.trans_err_mm_max = m->trans_err_mm_max;
    summary.rot_err_deg_mean = m->rot_err_deg_mean;
    summary.trans_err_mm_mean = m->trans_err_mm_mean;
    if (Status s = eval::update_metrics(metrics, manifest->scene, "registration", eval::to_json(*m)); !s) return s.error();
  }
  if (Status s = eval::record_stage_time(metrics, "registration", summary.seconds); !s) return s.error();
  return summary;
}

int run_register(const GlobalOptions& global, const RegisterOptions& options) {
  fs::path session_dir = fs::absolute(options.session).lexically_normal();
  if (session_dir.filename().empty()) session_dir = session_dir.parent_path();  // "session/"
  fs::path out = options.out.empty() ? session_dir.parent_path() : fs::path(options.out);
  if (out.empty()) out = ".";
  const fs::path truth = options.truth.empty() ? session_dir.parent_path() / "ground_truth" / "poses.json" : fs::path(options.truth);
  if (!options.truth.empty() && !fs::exists(truth)) return fail(truth.string() + ": no such ground-truth poses file");
  auto summary = run_registration_stage(global, session_dir, out, truth, options.voxel_size);
  if (!summary) return fail(summary.error());
  std::printf("tlsbim register: %zu/%zu stations registered, %zu edges (%zu dropped), %zu points in %s, %.1f s\n", summary->registered,
              summary->stations, summary->edges, summary->dropped_edges, summary->cloud_points, summary->cloud_path.c_str(),
              summary->seconds);
  if (summary->unverified > 0) std::printf("  unverified    %zu stations placed but not verified (see poses.json)\n", summary->unverified);
  std::printf("  poses         %s\n", summary->poses_path.c_str());
  if (summary->evaluated) {
    std::printf("  vs truth      rotation error max %.4f deg (mean %.4f), translation error max %.2f mm (mean %.2f)\n",
                summary->rot_err_deg_max, summary->rot_err_deg_mean, summary->trans_err_mm_max, summary->trans_err_mm_mean);
  }
  return 0;  // unregistered stations are a result, reported above, not a failure
}

}  // namespace tlsbim::app

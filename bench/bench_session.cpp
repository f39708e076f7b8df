// A simulated session end to end, timed stage by stage, with its accuracy against the truth:
// registration (and with --structure the room structure on the registered cloud). For the
// density sweep, the scanner profiles and the seeds the issues measure; prints one line per
// station and a summary line that the closing notes quote.
//   build/bench/bench_session --scene school-floor [--profile noisy] [--step 0.14] [--seed 5] [--structure] [-v]
// --write DIR leaves poses.json and truth.json there. Registration settings to compare: --min-range M, --loop-level L, --max-loops N, --merge-voxel M, --fixed (no data-derived thresholds).
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/log.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/pose_json.hpp"
#include "tlsbim/registration/poses_file.hpp"
#include "tlsbim/registration/voxel_grid.hpp"
#include "tlsbim/evaluation/registration_metrics.hpp"
#include "tlsbim/evaluation/structure_metrics.hpp"
#include "tlsbim/processing/structure.hpp"
#include "tlsbim/registration/register_session.hpp"
#include "tlsbim/scene/scanner_profiles.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/simulators/simulated_session.hpp"

namespace {

using namespace tlsbim;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

long peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024;
}

int usage_error(const char* why) {
  std::fprintf(stderr, "bench_session: %s\nusage: bench_session --scene S [--profile P] [--step DEG] [--seed N] [--structure] [-j N] [-v]\n", why);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_name = "living-room", profile, write_dir, check_pair;
  std::optional<double> step;
  std::optional<std::uint64_t> seed;
  bool structure = false, verbose = false, no_mixed = false, oracle = false;
  int threads = 0;
  reg::RegistrationConfig config;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    const bool has_value = a + 1 < argc;
    if (arg == "--scene" && has_value) scene_name = argv[++a];
    else if (arg == "--profile" && has_value) profile = argv[++a];
    else if (arg == "--step" && has_value) step = std::atof(argv[++a]);
    else if (arg == "--seed" && has_value) seed = std::strtoull(argv[++a], nullptr, 10);
    else if (arg == "-j" && has_value) threads = std::atoi(argv[++a]);
    else if (arg == "--structure") structure = true;
    else if (arg == "--min-range" && has_value) config.conditioning.min_range_m = std::atof(argv[++a]);
    else if (arg == "--loop-level" && has_value) config.loop_first_level = std::strtoul(argv[++a], nullptr, 10);
    else if (arg == "--max-loops" && has_value) config.max_loop_edges_per_station = std::strtoul(argv[++a], nullptr, 10);
    else if (arg == "--merge-voxel" && has_value) config.merge_voxel_m = std::atof(argv[++a]);
    else if (arg == "--fixed") config.adapt_to_data = false;
    else if (arg == "--no-level") config.conditioning.level = false;
    else if (arg == "--no-mixed") no_mixed = true;
    else if (arg == "--write" && has_value) write_dir = argv[++a];
    else if (arg == "--oracle-mixed") oracle = true;
    else if (arg == "--check-pair" && has_value) check_pair = argv[++a];
    else if (arg == "--keep-mixed") config.conditioning.filter_mixed_pixels = false;
    else if (arg == "--mixed-sigmas" && has_value) config.conditioning.mixed_pixels.continuity_sigmas = std::atof(argv[++a]);
    else if (arg == "--spread" && has_value) config.icp.normals.min_spread = static_cast<float>(std::atof(argv[++a]));
    else if (arg == "--incidence" && has_value) config.icp.normals.max_incidence_deg = static_cast<float>(std::atof(argv[++a]));
    else if (arg == "-v") verbose = true;
    else return usage_error(("unknown argument " + arg).c_str());
  }
  init_logging({!verbose, verbose});
  auto path = sim::find_scene(scene_name);
  if (!path) return usage_error(path.error().message.c_str());
  auto scene = sim::load_scene(*path);
  if (!scene) return usage_error(scene.error().message.c_str());
  if (!profile.empty()) {
    if (Status s = sim::apply_scanner_profile(profile, scene->scanner); !s) return usage_error(s.error().message.c_str());
  }
  if (step) scene->scanner.horizontal_step_deg = scene->scanner.vertical_step_deg = *step;
  if (no_mixed) scene->scanner.mixed_pixels = false;
  const std::uint64_t used_seed = seed.value_or(scene->seed);
  auto simulation = sim::SessionSimulation::create(*scene, used_seed);
  if (!simulation) return usage_error(simulation.error().message.c_str());

  // The scans first, so that registration is timed alone (as tlsbim register reads files).
  const auto t_scan = Clock::now();
  std::vector<PointCloud> scans;
  std::size_t points = 0;
  for (std::size_t k = 0; k < simulation->size(); ++k) {
    scans.push_back(simulation->scan(k, threads));
    if (oracle) {
      // Only returns within 4 sigma of the surface their ray meets (the simulator's noiseless cast).
      const Pose& T = simulation->station(k).T_world_scan_true;
      PointCloud kept;
      const auto& m = scene->scanner;
      for (std::size_t i = 0; i < scans.back().size(); ++i) {
        const Eigen::Vector3d p = scans.back().points[i].cast<double>();
        const double r = p.norm();
        const auto hit = simulation->simulator().cast(T.translation(), T.linear() * (p / r));
        if (hit && std::abs(hit->range - r) <= 4.0 * (m.range_noise + m.range_noise_per_m * r)) kept.push_back(scans.back().points[i], scans.back().intensity[i]);
      }
      scans.back() = std::move(kept);
    }
    points += scans.back().size();
  }
  const double scan_s = since(t_scan);
  std::vector<reg::StationInput> inputs;
  std::vector<Pose> truth;
  for (std::size_t k = 0; k < simulation->size(); ++k) {
    const auto& st = simulation->station(k);
    inputs.push_back({static_cast<int>(k), st.T_world_scan_odometry, "station " + std::to_string(k), st.inclination});
    truth.push_back(st.T_world_scan_true);
  }
  reg::keep_large_blocks_in_heap();
  config.threads = threads;
  if (!check_pair.empty()) {
    // The free-space test of one pair at its true relative pose (what a correct edge shows).
    const std::size_t a = std::stoul(check_pair.substr(0, check_pair.find(','))), b = std::stoul(check_pair.substr(check_pair.find(',') + 1));
    std::vector<SurfaceStatistics> stats;
    std::vector<reg::ConditionedScan> conditioned;
    for (std::size_t k : {a, b}) {
      auto c = reg::condition_scan(scans[k], inputs[k].inclination, config.conditioning, inputs[k].name);
      if (!c) return usage_error(c.error().message.c_str());
      stats.push_back(c->statistics);
      conditioned.push_back(std::move(c).value());
    }
    const auto t = reg::derive_thresholds(reg::summarise(stats), config.icp, config.overlap);
    std::vector<reg::ScanPyramid> pyramids;
    std::vector<reg::RangeImage> views;
    for (auto& c : conditioned) {
      pyramids.push_back(reg::build_pyramid(c.cloud_level, t.icp).value());
      views.push_back(reg::make_range_image(c.cloud_level.points, t.overlap.range_image_step_deg));
    }
    const auto level = [&](const Pose& T_scan, const Eigen::Matrix3d& R) { Pose L = T_scan; L.linear() = T_scan.linear() * R.transpose(); return L; };
    const Pose T_ab = level(truth[a], conditioned[0].R_level_scan).inverse() * level(truth[b], conditioned[1].R_level_scan);
    const auto& A = pyramids[0].levels[1];
    const auto& B = pyramids[1].levels[1];
    const auto ab = reg::check_free_space(views[0], B.tree.points(), &B.normals, T_ab, t.overlap.tolerance());
    const auto ba = reg::check_free_space(views[1], A.tree.points(), &A.normals, T_ab.inverse(), t.overlap.tolerance());
    std::printf("pair %zu-%zu at the truth: %zu/%zu violations/consistent (%zu checked), %zu/%zu (%zu checked): ratios %.3f %.3f\n", a, b,
                ab.violations, ab.consistent, ab.checked, ba.violations, ba.consistent, ba.checked, ab.ratio(), ba.ratio());
    if (std::getenv("DUMP_VIOLATIONS")) {
      // Which points of b violate a's free space at the truth.
      const auto tol = t.overlap.tolerance();
      int shown = 0;
      for (std::size_t i = 0; i < B.tree.points().size() && shown < 40; i += 7) {
        if (B.normals[i].squaredNorm() < 0.5f) continue;
        const Eigen::Vector3d p = T_ab * B.tree.points()[i].cast<double>();
        const double range = p.norm();
        const double az = std::atan2(p.y(), p.x()), el = std::asin(p.z() / range);
        const int c = static_cast<int>(std::floor((az + M_PI) / views[0].step_rad)), r = static_cast<int>(std::floor((el + M_PI / 2) / views[0].step_rad));
        if (c < 0 || r < 0 || r >= views[0].rows) continue;
        const std::size_t cell = static_cast<std::size_t>(r) * static_cast<std::size_t>(views[0].cols) + static_cast<std::size_t>(c % views[0].cols);
        const double seen = views[0].min_range[cell], nearest = views[0].min_range_3x3[cell];
        if (!std::isfinite(seen) || range >= nearest - tol.at(nearest)) continue;
        ++shown;
        const Eigen::Vector3d w = level(truth[a], conditioned[0].R_level_scan) * p;
        std::printf("  violation: world (%.2f, %.2f, %.2f) range %.2f, seen %.2f, 3x3 %.2f, az %.1f el %.1f, normal (%.2f %.2f %.2f)\n", w.x(), w.y(), w.z(), range, seen,
                    nearest, az * 57.3, el * 57.3, B.normals[i].x(), B.normals[i].y(), B.normals[i].z());
      }
    }
    auto icp = reg::align(pyramids[0], pyramids[1], T_ab, t.icp, 1);
    if (icp) std::printf("  ICP from the truth: converged %d, overlap %.3f, rmse %.2f mm, moved %.1f mm, %s\n", icp->converged, icp->overlap, 1e3 * icp->rmse,
                         1e3 * (icp->T_target_source.translation() - T_ab.translation()).norm(), icp->message.c_str());
    return 0;
  }
  const reg::ScanLoader load = [&scans](std::size_t k) -> Result<PointCloud> { return scans[k]; };
  const auto t_reg = Clock::now();
  auto registration = reg::register_stations(inputs, load, config);
  if (!registration) return usage_error(registration.error().message.c_str());
  auto merged = reg::merge_registered(*registration, load, config.merge_voxel_m, {}, threads);
  if (!merged) return usage_error(merged.error().message.c_str());
  const double reg_s = since(t_reg);
  scans.clear();
  scans.shrink_to_fit();

  if (!write_dir.empty()) {
    std::filesystem::create_directories(write_dir);
    (void)reg::write_poses(std::filesystem::path(write_dir) / "poses.json", *registration, scene->name, 0.0);
    nlohmann::json list = nlohmann::json::array();
    for (std::size_t k = 0; k < truth.size(); ++k) list.push_back({{"index", k}, {"T_world_scan", pose_to_json(truth[k])}});
    (void)write_json(std::filesystem::path(write_dir) / "truth.json", {{"format", "tlsbim-poses/1"}, {"stations", list}});
    (void)write_pcd(std::filesystem::path(write_dir) / "registered.pcd", *merged);
  }
  std::vector<std::optional<Pose>> estimated;
  for (const auto& s : registration->stations) estimated.push_back(s.registered ? std::optional<Pose>(s.T_world_scan) : std::nullopt);
  auto metrics = eval::evaluate_registration(estimated, truth, registration->anchor);
  std::printf("registration: %s\n", registration->thresholds.summary.c_str());
  for (const auto& note : registration->notes) std::printf("note: %s\n", note.c_str());
  double worst_unverified_m = 0.0;
  for (std::size_t k = 0; k < registration->stations.size(); ++k) {
    const auto& s = registration->stations[k];
    const auto& r = s.scan;
    std::string err = "-";
    if (metrics && s.registered) {
      const auto& e = metrics->per_station[k];
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.4f deg %.2f mm", e.rot_err_deg, e.trans_err_mm);
      err = buf;
    } else if (metrics && s.placed) {
      // How far off an unverified placement is (carried into the truth by the anchor).
      const Pose X = eval::truth_from_estimate(registration->stations[static_cast<std::size_t>(registration->anchor)].T_world_scan,
                                               truth[static_cast<std::size_t>(registration->anchor)]);
      const double off = ((X * s.T_world_scan).translation() - truth[k].translation()).norm();
      worst_unverified_m = std::max(worst_unverified_m, off);
      char buf[64];
      std::snprintf(buf, sizeof buf, "unverified, %.1f mm off", 1e3 * off);
      err = buf;
    }
    std::printf("  station %2zu %-12s %-22s tilt %.2f deg (%s), noise %.1f mm, step %.3f deg, %zu near-range, %zu mixed; %s%s\n", k,
                s.registered ? "registered" : (s.placed ? "placed" : "unregistered"), err.c_str(), r.tilt_deg, to_string(r.level_source),
                r.range_noise_mm, r.angular_step_deg, r.near_range, r.mixed_pixels, s.registered ? s.verification.c_str() : s.reason.c_str(), "");
  }
  std::printf("summary: scene %s profile %s step %.2f seed %llu: %zu points scanned in %.1f s; registered %zu/%zu (%zu placed), "
              "rot max %.4f deg, trans max %.2f mm; %zu edges; registration + merge %.1f s (%zu merged points), peak %ld MB\n",
              scene->name.c_str(), scene->scanner.profile.c_str(), scene->scanner.horizontal_step_deg,
              static_cast<unsigned long long>(used_seed), points, scan_s, registration->registered_count(), registration->stations.size(),
              registration->placed_count(), metrics ? metrics->rot_err_deg_max : -1.0, metrics ? metrics->trans_err_mm_max : -1.0, registration->edges.size(), reg_s,
              merged->size(), peak_rss_mb());
  if (!structure) return 0;

  std::vector<Eigen::Vector3d> stations;
  for (const auto& s : registration->stations) {
    if (s.registered) stations.push_back(s.T_world_scan.translation());
  }
  proc::StructureConfig structure_config;
  const auto t_structure = Clock::now();
  auto model = proc::extract_structure(*merged, stations, structure_config);
  const double structure_s = since(t_structure);
  if (!model) {
    std::printf("structure: %s\n", model.error().message.c_str());
    return 1;
  }
  const Pose X = eval::truth_from_estimate(registration->stations[static_cast<std::size_t>(registration->anchor)].T_world_scan,
                                           truth[static_cast<std::size_t>(registration->anchor)]);
  const eval::StructureMetrics m = eval::evaluate_structure(proc::transformed(*model, X), *scene);
  for (const auto& n : model->notes) std::printf("  note: %s\n", n.c_str());
  if (verbose) {
    for (const auto& r : m.per_wall) {
      std::printf("  wall %-18s %-16s delta %.3f cm  alpha %.4f deg  d_h %.3f cm  d_w %.3f cm\n", r.gt.c_str(), r.model.c_str(), r.delta_cm,
                  r.alpha_deg, r.dh_cm, r.dw_cm);
    }
  }
  std::printf("structure: walls %zu/%zu matched, %zu missed, %zu false; rooms %zu/%zu; columns %zu/%zu; delta %.3f cm, alpha %.4f deg, "
              "d_h %.3f cm, d_w %.3f cm; %.2f s; register + model %.1f s, peak %ld MB\n",
              m.walls.matched, m.walls.gt, m.walls.missed, m.walls.false_positive, m.rooms.matched, m.rooms.gt, m.columns.matched, m.columns.gt,
              m.delta_cm_mean, m.alpha_deg_mean, m.dh_cm_mean, m.dw_cm_mean, structure_s, reg_s + structure_s, peak_rss_mb());
  return 0;
}

// Registration speed and accuracy (issue 4), living room at the default scanner density,
// the default odometry drift:
//  - pairwise: our multi-scale point-to-plane ICP against pcl::GeneralizedIterativeClosestPoint
//    and pcl::IterativeClosestPointWithNormals, side by side in one process, on the same four
//    station pairs (0-1 .. 3-4), the same 3 cm voxel clouds and the same initial guess (the
//    odometry prior). Each method's time includes what it needs beyond the shared input:
//    our pyramid and normals, GICP's covariances, PCL normals (NormalEstimationOMP, 2 threads)
//    for ICP-with-normals. Counters give the final rotation / translation error against the
//    true relative pose; the summary after the run prints the speed ratios.
//  - session: the whole living-room registration (5 stations) from the session directory:
//    read the scans, register, merge, write registered.pcd and poses.json.
//   build/bench/bench_registration
#include <benchmark/benchmark.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <thread>

#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/pcl_conversion.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/registration/icp.hpp"
#include "tlsbim/registration/poses_file.hpp"
#include "tlsbim/registration/register_session.hpp"
#include "tlsbim/registration/voxel_grid.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/scene/scene_mesh.hpp"
#include "tlsbim/simulators/tls_simulator.hpp"

namespace {

using namespace tlsbim;
namespace fs = std::filesystem;

constexpr double kInputVoxel = 0.03;  // the shared input of the pairwise comparison

struct LivingRoom {
  std::vector<PointCloud> scans;        // scanner frame, default density
  std::vector<PointCloud> voxelised;    // the same at kInputVoxel
  std::vector<Pose> T_true, T_prior;
  fs::path session_dir;                 // the same scans as a session directory
};

const LivingRoom& living_room() {
  static const LivingRoom room = [] {
    LivingRoom r;
    auto scene = sim::load_scene(std::string(TLSBIM_SCENE_DIR) + "/living-room.yaml");
    if (!scene) {
      std::fprintf(stderr, "%s\n", scene.error().message.c_str());
      std::exit(1);
    }
    auto simulator = sim::TlsSimulator::create(sim::build_scene_mesh(*scene), scene->scanner);
    const auto poses = sim::plan_station_poses(*scene, scene->seed);
    const Pose T_bs = sim::T_base_scanner(scene->scanner);
    r.session_dir = fs::temp_directory_path() / ("tlsbim-bench-registration-" + std::to_string(::getpid()));
    fs::remove_all(r.session_dir);
    acq::SessionManifest manifest;
    manifest.scene = scene->name;
    manifest.seed = scene->seed;
    manifest.T_base_scanner = T_bs;
    auto writer = acq::SessionWriter::create(r.session_dir, manifest);
    if (!writer) {
      std::fprintf(stderr, "%s\n", writer.error().message.c_str());
      std::exit(1);
    }
    for (std::size_t i = 0; i < poses.T_world_base_true.size(); ++i) {
      sim::ScanOptions options;
      options.seed = derive_seed(scene->seed, 0x5CA7, i);
      r.T_true.push_back(poses.T_world_base_true[i] * T_bs);
      r.T_prior.push_back(poses.T_world_base_odometry[i] * T_bs);
      r.scans.push_back(simulator.value()->scan(r.T_true.back(), options));
      r.voxelised.push_back(reg::voxel_downsample(r.scans.back(), kInputVoxel).value());
      acq::StationRecord record;
      record.index = static_cast<int>(i);
      record.T_world_scan_odometry = r.T_prior.back();
      if (Status s = writer->add_station(record, r.scans.back()); !s) {
        std::fprintf(stderr, "%s\n", s.error().message.c_str());
        std::exit(1);
      }
    }
    return r;
  }();
  return room;
}

struct PairStats {
  double seconds = 0.0, rot_max = 0.0, trans_max = 0.0, rot_sum = 0.0, trans_sum = 0.0;
  int pairs = 0;
  void add(double s, const Pose& T, const Pose& T_true) {
    const double rot = rad_to_deg(rotation_angle_between(T, T_true)), trans = (T.translation() - T_true.translation()).norm() * 1e3;
    seconds += s;
    rot_max = std::max(rot_max, rot);
    trans_max = std::max(trans_max, trans);
    rot_sum += rot;
    trans_sum += trans;
    ++pairs;
  }
};
std::map<std::string, PairStats>& results() {
  static std::map<std::string, PairStats> r;
  return r;
}

void report(benchmark::State& state, const std::string& name, const PairStats& s) {
  state.counters["s_per_pair"] = s.seconds / s.pairs;
  state.counters["rot_err_deg_max"] = s.rot_max;
  state.counters["trans_err_mm_max"] = s.trans_max;
  state.counters["rot_err_deg_mean"] = s.rot_sum / s.pairs;
  state.counters["trans_err_mm_mean"] = s.trans_sum / s.pairs;
  results()[name] = s;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Pair k: station k (target) and k + 1 (source), guess from the odometry prior.
Pose guess_of(const LivingRoom& r, std::size_t k) { return r.T_prior[k].inverse() * r.T_prior[k + 1]; }
Pose truth_of(const LivingRoom& r, std::size_t k) { return r.T_true[k].inverse() * r.T_true[k + 1]; }

void BM_PairwiseOurs(benchmark::State& state) {
  const LivingRoom& r = living_room();
  PairStats stats;
  for (auto _ : state) {
    stats = {};
    for (std::size_t k = 0; k + 1 < r.voxelised.size(); ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      reg::IcpConfig config;
      config.yaw_search_deg = state.range(0) == 2 ? 0.0 : 30.0;  // as registration runs it for a new station
      config.threads = state.range(0) == 1 ? 1 : 0;
      auto result = reg::align_clouds(r.voxelised[k], r.voxelised[k + 1], guess_of(r, k), config);
      const double s = seconds_since(t0);
      if (!result || !result->converged) {
        state.SkipWithError("our ICP failed");
        return;
      }
      stats.add(s, result->T_target_source, truth_of(r, k));
    }
  }
  report(state, state.range(0) == 0 ? "ours" : state.range(0) == 1 ? "ours_1_thread" : "ours_no_yaw_search", stats);
}
BENCHMARK(BM_PairwiseOurs)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3)->Arg(0);
// One thread, as PCL's GICP runs in 1.13; and without the yaw hypotheses (a guess within
// ICP's basin, as the PCL methods get).
BENCHMARK(BM_PairwiseOurs)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3)->Arg(1);
BENCHMARK(BM_PairwiseOurs)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3)->Arg(2);

void BM_PairwisePclGicp(benchmark::State& state) {
  const LivingRoom& r = living_room();
  PairStats stats;
  for (auto _ : state) {
    stats = {};
    for (std::size_t k = 0; k + 1 < r.voxelised.size(); ++k) {
      const auto target = to_pcl_xyz(r.voxelised[k]), source = to_pcl_xyz(r.voxelised[k + 1]);
      const auto t0 = std::chrono::steady_clock::now();
      pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
      gicp.setInputTarget(target);
      gicp.setInputSource(source);
      gicp.setMaxCorrespondenceDistance(0.3);  // the prior is off by up to ~10 cm and 4 deg
      gicp.setMaximumIterations(50);
      gicp.setTransformationEpsilon(1e-9);
      gicp.setRotationEpsilon(1e-9);
      pcl::PointCloud<pcl::PointXYZ> aligned;
      gicp.align(aligned, guess_of(r, k).matrix().cast<float>());
      const double s = seconds_since(t0);
      Pose T = Pose::Identity();
      T.matrix() = gicp.getFinalTransformation().cast<double>();
      stats.add(s, reg::orthonormalised(T), truth_of(r, k));
    }
  }
  report(state, "pcl_gicp", stats);
}
BENCHMARK(BM_PairwisePclGicp)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

void BM_PairwisePclIcpWithNormals(benchmark::State& state) {
  const LivingRoom& r = living_room();
  PairStats stats;
  const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  for (auto _ : state) {
    stats = {};
    for (std::size_t k = 0; k + 1 < r.voxelised.size(); ++k) {
      const auto target_xyz = to_pcl_xyz(r.voxelised[k]), source_xyz = to_pcl_xyz(r.voxelised[k + 1]);
      const auto t0 = std::chrono::steady_clock::now();
      auto with_normals = [threads](const pcl::PointCloud<pcl::PointXYZ>::Ptr& xyz) {
        pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads);
        ne.setInputCloud(xyz);
        ne.setKSearch(12);
        ne.setViewPoint(0.0f, 0.0f, 0.0f);
        pcl::PointCloud<pcl::Normal> normals;
        ne.compute(normals);
        pcl::PointCloud<pcl::PointNormal>::Ptr out(new pcl::PointCloud<pcl::PointNormal>);
        pcl::concatenateFields(*xyz, normals, *out);
        return out;
      };
      const auto target = with_normals(target_xyz), source = with_normals(source_xyz);
      pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
      icp.setInputTarget(target);
      icp.setInputSource(source);
      icp.setMaxCorrespondenceDistance(0.3);
      icp.setMaximumIterations(50);
      icp.setTransformationEpsilon(1e-9);
      pcl::PointCloud<pcl::PointNormal> aligned;
      icp.align(aligned, guess_of(r, k).matrix().cast<float>());
      const double s = seconds_since(t0);
      Pose T = Pose::Identity();
      T.matrix() = icp.getFinalTransformation().cast<double>();
      stats.add(s, reg::orthonormalised(T), truth_of(r, k));
    }
  }
  report(state, "pcl_icp_normals", stats);
}
BENCHMARK(BM_PairwisePclIcpWithNormals)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// The whole stage as `tlsbim register` runs it, from and to files.
void BM_LivingRoomSession(benchmark::State& state) {
  const LivingRoom& r = living_room();
  const fs::path out = r.session_dir.parent_path() / (r.session_dir.filename().string() + "-out");
  std::size_t registered = 0, points = 0;
  for (auto _ : state) {
    auto manifest = acq::read_session(r.session_dir);
    if (!manifest) {
      state.SkipWithError(manifest.error().message.c_str());
      return;
    }
    std::vector<reg::StationInput> inputs;
    for (const auto& s : manifest->stations) inputs.push_back({s.index, s.T_world_scan_odometry, s.scan_file, s.inclination});
    const auto& records = manifest->stations;
    const fs::path dir = r.session_dir;
    const reg::ScanLoader load =
        reg::make_caching_loader([&](std::size_t k) { return read_pcd(dir / records[k].scan_file); }, std::size_t{2} << 30);
    reg::RegistrationConfig config;
    auto registration = reg::register_stations(inputs, load, config);
    if (!registration) {
      state.SkipWithError(registration.error().message.c_str());
      return;
    }
    auto cloud = reg::merge_registered(*registration, load, config.merge_voxel_m);
    fs::create_directories(out);
    if (!cloud || !write_pcd(out / "registered.pcd", *cloud) ||
        !reg::write_poses(out / "poses.json", *registration, manifest->scene, config.merge_voxel_m)) {
      state.SkipWithError("merging or writing failed");
      return;
    }
    registered = registration->registered_count();
    points = cloud->size();
  }
  state.counters["stations_registered"] = static_cast<double>(registered);
  state.counters["registered_pcd_points"] = static_cast<double>(points);
  fs::remove_all(out);
}
BENCHMARK(BM_LivingRoomSession)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace

int main(int argc, char** argv) {
  reg::keep_large_blocks_in_heap();  // as tlsbim does
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  const auto& r = results();
  if (r.count("ours") != 0) {
    const PairStats& ours = r.at("ours");
    std::printf("\npairwise, %d living-room pairs from the odometry prior, %.0f mm voxel input:\n", ours.pairs, kInputVoxel * 1e3);
    for (const auto& [name, s] : r) {
      std::printf("  %-18s %7.3f s/pair  rotation error max %.4f deg (mean %.4f)  translation error max %.2f mm (mean %.2f)",
                  name.c_str(), s.seconds / s.pairs, s.rot_max, s.rot_sum / s.pairs, s.trans_max, s.trans_sum / s.pairs);
      if (name.rfind("ours", 0) != 0) std::printf("  ours is %.1fx faster", (s.seconds / s.pairs) / (ours.seconds / ours.pairs));
      std::printf("\n");
    }
  }
  fs::remove_all(living_room().session_dir);
  return 0;
}

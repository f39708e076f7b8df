// Ray-cast TLS simulation: rays per second for a full default-density scan of the living
// room. Target (issue 2): >= 10 M rays/s with 2 threads.
//   build/bench/bench_raycast --benchmark_filter=LivingRoom
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/scene/scene_mesh.hpp"
#include "tlsbim/simulators/tls_simulator.hpp"

namespace {

using namespace tlsbim;

struct LivingRoom {
  sim::Scene scene;
  std::unique_ptr<sim::TlsSimulator> simulator;
  std::vector<Pose> T_world_scan;

  LivingRoom() {
    auto loaded = sim::load_scene(std::string(TLSBIM_SCENE_DIR) + "/living-room.yaml");
    if (!loaded) {
      std::fprintf(stderr, "%s\n", loaded.error().message.c_str());
      std::exit(1);
    }
    scene = loaded.value();
    auto created = sim::TlsSimulator::create(sim::build_scene_mesh(scene), scene.scanner);
    if (!created) {
      std::fprintf(stderr, "%s\n", created.error().message.c_str());
      std::exit(1);
    }
    simulator = std::move(created).value();
    const auto poses = sim::plan_station_poses(scene, scene.seed);
    for (const auto& T : poses.T_world_base_true) T_world_scan.push_back(T * sim::T_base_scanner(scene.scanner));
  }
};

const LivingRoom& living_room() {
  static const LivingRoom fixture;
  return fixture;
}

// A whole scan (ray casting, noise, mixed pixels, point assembly) per iteration, cycling
// through the plan's stations.
void BM_LivingRoomScan(benchmark::State& state) {
  const LivingRoom& f = living_room();
  sim::ScanOptions options;
  options.threads = static_cast<int>(state.range(0));
  std::size_t station = 0, rays = 0, points = 0;
  for (auto _ : state) {
    options.seed = station;
    sim::ScanStats stats;
    const PointCloud cloud = f.simulator->scan(f.T_world_scan[station % f.T_world_scan.size()], options, &stats);
    benchmark::DoNotOptimize(cloud.points.data());
    rays += stats.rays;
    points += stats.returns;
    ++station;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(rays));
  state.counters["rays_per_s"] = benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
  state.counters["points_per_scan"] = static_cast<double>(points) / static_cast<double>(station);
}
BENCHMARK(BM_LivingRoomScan)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// Building the BVH for the scene mesh (once per session).
void BM_LivingRoomBuild(benchmark::State& state) {
  const LivingRoom& f = living_room();
  const TriangleMesh mesh = sim::build_scene_mesh(f.scene);
  for (auto _ : state) {
    auto simulator = sim::TlsSimulator::create(mesh, f.scene.scanner);
    benchmark::DoNotOptimize(simulator.ok());
  }
  state.counters["triangles"] = static_cast<double>(mesh.triangle_count());
}
BENCHMARK(BM_LivingRoomBuild)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

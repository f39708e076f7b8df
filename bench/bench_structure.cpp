// Room structure (floor/ceiling, rooms, walls, columns, B-Rep) on the merged living-room
// cloud at the default scanner density (>= 5 M points). Target (issue 3): <= 3 s on 2 cores.
// Openings and their regularisation on that model. Target (issue 12): <= 1 s on 2 cores.
//   build/bench/bench_structure
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/processing/openings.hpp"
#include "tlsbim/processing/regularise.hpp"
#include "tlsbim/processing/structure.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/scene/scene_mesh.hpp"
#include "tlsbim/simulators/tls_simulator.hpp"

namespace {

using namespace tlsbim;

struct Merged {
  PointCloud cloud_world;
  std::vector<Eigen::Vector3d> stations;
};

const Merged& living_room() {
  static const Merged merged = [] {
    Merged m;
    auto scene = sim::load_scene(std::string(TLSBIM_SCENE_DIR) + "/living-room.yaml");
    if (!scene) {
      std::fprintf(stderr, "%s\n", scene.error().message.c_str());
      std::exit(1);
    }
    auto simulator = sim::TlsSimulator::create(sim::build_scene_mesh(*scene), scene->scanner);
    const auto poses = sim::plan_station_poses(*scene, scene->seed);
    for (std::size_t i = 0; i < poses.T_world_base_true.size(); ++i) {
      const Pose T = poses.T_world_base_true[i] * sim::T_base_scanner(scene->scanner);
      sim::ScanOptions options;
      options.seed = derive_seed(scene->seed, 0x5CA7, i);
      m.cloud_world.append(transformed(simulator.value()->scan(T, options), T));
      m.stations.push_back(T.translation());
    }
    return m;
  }();
  return merged;
}

long peak_rss_kb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

void BM_LivingRoomStructure(benchmark::State& state) {
  const Merged& m = living_room();
  const long rss_before = peak_rss_kb();
  std::size_t walls = 0;
  for (auto _ : state) {
    auto model = proc::extract_structure(m.cloud_world, m.stations);
    if (!model) {
      state.SkipWithError(model.error().message.c_str());
      return;
    }
    walls = model->walls.size();
    benchmark::DoNotOptimize(model->walls.data());
  }
  state.counters["points"] = static_cast<double>(m.cloud_world.size());
  state.counters["walls"] = static_cast<double>(walls);
  state.counters["points_per_s"] = benchmark::Counter(static_cast<double>(m.cloud_world.size()) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  // Peak resident memory the stage added on top of holding the input cloud.
  state.counters["peak_extra_MiB"] = static_cast<double>(peak_rss_kb() - rss_before) / 1024.0;
  state.counters["peak_total_MiB"] = static_cast<double>(peak_rss_kb()) / 1024.0;
}
BENCHMARK(BM_LivingRoomStructure)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

void BM_LivingRoomOpenings(benchmark::State& state) {
  const Merged& m = living_room();
  auto structure = proc::extract_structure(m.cloud_world, m.stations);
  if (!structure) {
    state.SkipWithError(structure.error().message.c_str());
    return;
  }
  std::size_t openings = 0;
  for (auto _ : state) {
    proc::BuildingModel model = *structure;
    (void)proc::find_openings(m.cloud_world, m.stations, model);
    (void)proc::regularise_openings(model);
    openings = model.openings.size();
    benchmark::DoNotOptimize(model.openings.data());
  }
  state.counters["points"] = static_cast<double>(m.cloud_world.size());
  state.counters["openings"] = static_cast<double>(openings);
}
BENCHMARK(BM_LivingRoomOpenings)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();

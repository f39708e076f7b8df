// TLS data stream: points per second from the simulated unit to TlsUnit::download over
// loopback (encode, CRC32 both ways, TCP, decode into a PointCloud). Target (issue 5):
// >= 5 M points/s. The scan (0.2 deg program, ~1.35 M points) is cast once, outside the timing.
//   build/bench/bench_tls_stream
// Measured on the shared 2-core development machine (Release, load average ~2.5): 17.7-19.2 M
// points/s with 4096-point blocks (the default), 20-29 M points/s with 16384-point blocks.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/tls/tls_unit.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/scene/scene_mesh.hpp"
#include "tlsbim/simulators/tls/tls_unit_simulator.hpp"

namespace {

using namespace tlsbim;

const char* kBoxRoom = R"(scene: bench-box
scanner: {height: 1.3, mixed_pixels: false}
rooms:
  - {id: box, floor: 0, ceiling: 2.6, outline: [[0,0], [6,0], [6,4], [0,4]]}
stations: [[2.0, 1.5]]
)";

[[noreturn]] void die(const Error& e) {
  std::fprintf(stderr, "%s\n", e.message.c_str());
  std::exit(1);
}

void BM_TlsStreamDownload(benchmark::State& state) {
  auto scene = sim::parse_scene(kBoxRoom, "bench-box");
  if (!scene) die(scene.error());
  sim::WorldState world(pose_from_xyz_yaw(2.0, 1.5, 0.0, 0.0));
  sim::TlsUnitSimulatorConfig config;
  config.scanner = scene->scanner;
  config.points_per_block = static_cast<std::uint16_t>(state.range(0));
  const TriangleMesh mesh = sim::build_scene_mesh(*scene);
  auto simulator = sim::TlsUnitSimulator::start(mesh, world, config);
  if (!simulator) die(simulator.error());
  auto unit = dev::tls::TlsUnit::connect("127.0.0.1", (*simulator)->modbus_port());
  if (!unit) die(unit.error());
  if (auto st = (*unit)->set_program(dev::tls::TlsProgram{}); !st) die(st.error());
  auto id = (*unit)->start_scan();
  if (!id) die(id.error());
  if (auto done = (*unit)->wait_until_scanned(std::chrono::seconds(60)); !done) die(done.error());
  std::size_t points = 0;
  for (auto _ : state) {
    auto cloud = (*unit)->download(*id);
    if (!cloud) die(cloud.error());
    points += cloud->size();
    benchmark::DoNotOptimize(cloud->points.data());
  }
  state.counters["points/s"] = benchmark::Counter(static_cast<double>(points), benchmark::Counter::kIsRate);
  state.counters["points"] = static_cast<double>(points) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_TlsStreamDownload)->Arg(4096)->Arg(16384)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

// E57 write and read speed (issue 11: >= 10 M points/s on 2 cores), on a 4 M-point scan as
// float and as scaled-integer coordinates, and PCD for comparison. Files go to $TMPDIR.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "tlsbim/common/e57_io.hpp"
#include "tlsbim/common/pcd_io.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;

const PointCloud& scan() {
  static const PointCloud cloud = [] {
    PointCloud c;
    const std::size_t n = 4'000'000;
    c.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double t = static_cast<double>(i);
      const double az = 0.0037 * t, el = -1.0 + 2.0 * std::fmod(0.00071 * t, 1.0), r = 1.5 + 8.0 * std::fmod(0.37 * t, 1.0);
      c.push_back(Eigen::Vector3d(r * std::cos(el) * std::cos(az), r * std::cos(el) * std::sin(az), r * std::sin(el)).cast<float>(),
                  static_cast<float>(std::fmod(0.011 * t, 1.0)));
    }
    return c;
  }();
  return cloud;
}

fs::path file(const char* name) { return fs::temp_directory_path() / (std::string("tlsbim-bench-") + std::to_string(::getpid()) + name); }

E57WriteOptions options_of(int64_t scaled) {
  E57WriteOptions o;
  if (scaled != 0) o.coordinates = E57Coordinates::cartesian_scaled;
  return o;
}

void BM_WriteE57(benchmark::State& state) {
  const fs::path path = file(".e57");
  (void)scan();  // made before the clock runs
  for (auto _ : state) {
    if (!write_e57(path, {{"scan", &scan(), Pose::Identity(), nullptr}}, options_of(state.range(0))).ok()) state.SkipWithError("write failed");
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(scan().size()));
  state.counters["MB"] = static_cast<double>(fs::file_size(path)) / 1e6;
  fs::remove(path);
}

void BM_ReadE57(benchmark::State& state) {
  const fs::path path = file(".e57");
  if (!write_e57(path, {{"scan", &scan(), Pose::Identity(), nullptr}}, options_of(state.range(0))).ok()) state.SkipWithError("write failed");
  for (auto _ : state) {
    auto reader = E57Reader::open(path);
    if (!reader) state.SkipWithError(reader.error().message.c_str());
    auto cloud = reader->read_scan(0);
    if (!cloud || cloud->size() != scan().size()) state.SkipWithError("read failed");
    benchmark::DoNotOptimize(cloud->points.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(scan().size()));
  fs::remove(path);
}

void BM_ReadPcd(benchmark::State& state) {
  const fs::path path = file(".pcd");
  if (!write_pcd(path, scan()).ok()) state.SkipWithError("write failed");
  for (auto _ : state) {
    auto cloud = read_pcd(path);
    if (!cloud) state.SkipWithError(cloud.error().message.c_str());
    benchmark::DoNotOptimize(cloud->points.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(scan().size()));
  fs::remove(path);
}

BENCHMARK(BM_WriteE57)->ArgName("scaled")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadE57)->ArgName("scaled")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadPcd)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace tlsbim

BENCHMARK_MAIN();

// Frames per second through the virtual CAN hub: one node sends a burst, another receives
// it (hub thread in between: two socket hops per frame). Bursts stay well below the AF_UNIX
// socket buffers so that no frame is lost to overflow; a lost frame aborts the benchmark.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <chrono>
#include <string>

#include "tlsbim/devices/can/virtual_can_channel.hpp"
#include "tlsbim/devices/can/virtual_can_hub.hpp"

using namespace std::chrono_literals;
using namespace tlsbim::dev;

static void BM_VirtualCanHubThroughput(benchmark::State& state) {
  const auto burst = static_cast<int>(state.range(0));
  const auto receivers = static_cast<int>(state.range(1));
  VirtualCanHubConfig config;
  config.path = "/tmp/tlsbim-bench-can-" + std::to_string(::getpid()) + ".sock";
  auto hub = VirtualCanHub::start(config);
  if (!hub) {
    state.SkipWithError(hub.error().message.c_str());
    return;
  }
  auto sender = VirtualCanChannel::connect(config.path);
  std::vector<std::unique_ptr<VirtualCanChannel>> sinks;
  for (int i = 0; i < receivers; ++i) sinks.push_back(std::move(VirtualCanChannel::connect(config.path).value()));
  if (!sender || !(*hub)->wait_for_nodes(static_cast<std::size_t>(receivers) + 1, 2s)) {
    state.SkipWithError("nodes did not connect");
    return;
  }
  can_frame frame{};
  frame.can_id = 0x211;
  frame.len = 8;
  std::int64_t frames = 0;
  for (auto _ : state) {
    for (int i = 0; i < burst; ++i) {
      frame.data[7] = static_cast<__u8>(i);
      if (!(*sender)->send(frame, 1s)) {
        state.SkipWithError("send failed");
        return;
      }
    }
    for (auto& sink : sinks) {
      for (int i = 0; i < burst; ++i) {
        auto got = sink->receive(1s);
        if (!got) {
          state.SkipWithError(got.error().message.c_str());
          return;
        }
        benchmark::DoNotOptimize(got->data[7]);
      }
    }
    frames += burst;
  }
  state.SetItemsProcessed(frames);  // frames sent; each reached every receiver
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_VirtualCanHubThroughput)->Args({1, 1})->Args({32, 1})->Args({32, 2})->UseRealTime();

BENCHMARK_MAIN();

// Private helper: split [0, n) into one contiguous chunk per worker thread.
#pragma once

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace tlsbim::reg::detail {

inline int resolve_threads(int threads) {
  if (threads > 0) return threads;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// Calls f(begin, end, worker) for `workers` chunks, worker 0 on the calling thread. Small
// ranges run inline: a thread start costs more than a few thousand kd-tree queries.
template <class F>
void parallel_for(std::size_t n, int threads, F&& f, std::size_t min_per_worker = 2048) {
  const std::size_t max_workers = std::max<std::size_t>(1, n / std::max<std::size_t>(1, min_per_worker));
  const std::size_t workers = std::min<std::size_t>(static_cast<std::size_t>(resolve_threads(threads)), max_workers);
  if (workers <= 1) {
    f(std::size_t{0}, n, std::size_t{0});
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  const std::size_t chunk = (n + workers - 1) / workers;
  for (std::size_t w = 1; w < workers; ++w) {
    const std::size_t b = std::min(n, w * chunk), e = std::min(n, b + chunk);
    pool.emplace_back([&f, b, e, w] { f(b, e, w); });
  }
  f(std::size_t{0}, std::min(n, chunk), std::size_t{0});
  for (auto& t : pool) t.join();
}

// The number of workers parallel_for will use for n items.
inline std::size_t worker_count(std::size_t n, int threads, std::size_t min_per_worker = 2048) {
  const std::size_t max_workers = std::max<std::size_t>(1, n / std::max<std::size_t>(1, min_per_worker));
  return std::min<std::size_t>(static_cast<std::size_t>(resolve_threads(threads)), max_workers);
}

}  // namespace tlsbim::reg::detail

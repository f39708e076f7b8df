// Splitting work over threads: contiguous chunks for many small items (points), one item at a
// time for few large ones (walls, rooms). Every worker's exceptions are the caller's bug: the
// callables here do not throw.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace tlsbim {

// threads > 0 as given; 0 = every core.
inline int resolve_threads(int threads) {
  if (threads > 0) return threads;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// The number of workers parallel_for uses for n items.
inline std::size_t worker_count(std::size_t n, int threads, std::size_t min_per_worker = 2048) {
  const std::size_t max_workers = std::max<std::size_t>(1, n / std::max<std::size_t>(1, min_per_worker));
  return std::min<std::size_t>(static_cast<std::size_t>(resolve_threads(threads)), max_workers);
}

// Calls f(begin, end, worker) for one contiguous chunk of [0, n) per worker, worker 0 on the
// calling thread. Small ranges run inline: a thread start costs more than a few thousand
// kd-tree queries.
template <class F>
void parallel_for(std::size_t n, int threads, F&& f, std::size_t min_per_worker = 2048) {
  const std::size_t workers = worker_count(n, threads, min_per_worker);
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

// Calls f(i) for every i in [0, n), each worker taking the next index when it is free, so
// items of very different cost (a long wall, a short one) keep every worker busy. Results
// must go to slot i, never depend on which worker ran it: the outcome is the same for any
// thread count.
template <class F>
void parallel_for_each_index(std::size_t n, int threads, F&& f) {
  const std::size_t workers = std::min<std::size_t>(static_cast<std::size_t>(resolve_threads(threads)), n);
  if (workers <= 1) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t i = next++; i < n; i = next++) f(i);
  };
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
}

}  // namespace tlsbim

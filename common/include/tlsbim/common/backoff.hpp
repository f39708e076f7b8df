// Bounded exponential back-off, the one rule every retry and reconnect in the tree uses: the
// n-th retry (1-based) waits min(initial * 2^(n-1), max). Drivers, simulators and the
// session hold one of these in their config instead of their own doubling loop.
#pragma once

#include <algorithm>
#include <chrono>

namespace tlsbim {

struct Backoff {
  std::chrono::milliseconds initial{20};
  std::chrono::milliseconds max{1000};

  // The wait before retry `retry` (1 for the first); at least 1 ms, never beyond max.
  constexpr std::chrono::milliseconds delay(int retry) const noexcept {
    auto d = std::max(initial, std::chrono::milliseconds(1));
    const auto cap = std::max(max, d);
    for (int i = 1; i < retry && d < cap; ++i) d *= 2;
    return std::min(d, cap);
  }
};

}  // namespace tlsbim

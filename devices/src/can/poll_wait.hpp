// poll() one descriptor with a deadline, retrying on EINTR. Private to the CAN transports.
#pragma once

#include <poll.h>

#include <cerrno>
#include <chrono>

namespace tlsbim::dev::detail {

// 1 ready, 0 timed out, -1 error (errno set).
inline int poll_one(int fd, short events, std::chrono::milliseconds timeout, short* revents) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    pollfd p{fd, events, 0};
    const int rc = ::poll(&p, 1, static_cast<int>(std::max<long long>(0, left.count())));
    if (rc < 0 && errno == EINTR) continue;
    if (rc > 0 && revents != nullptr) *revents = p.revents;
    return rc;
  }
}

}  // namespace tlsbim::dev::detail

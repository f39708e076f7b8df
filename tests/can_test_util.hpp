// Shared by the CAN tests: a unique socket path per hub.
#pragma once

#include <unistd.h>

#include <atomic>
#include <string>

namespace tlsbim::test {

inline std::string unique_socket_path(const char* tag) {
  static std::atomic<int> counter{0};
  return "/tmp/tlsbim-" + std::string(tag) + "-" + std::to_string(::getpid()) + "-" +
         std::to_string(counter.fetch_add(1)) + ".sock";
}

}  // namespace tlsbim::test

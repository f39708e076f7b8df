// Logging through spdlog. The CLI configures it once at start-up; library code only logs.
#pragma once

#include <spdlog/spdlog.h>

namespace tlsbim {

struct LogOptions {
  bool quiet = false;    // warnings and errors only
  bool verbose = false;  // debug messages too
};

// Installs a stderr logger named "tlsbim" as spdlog's default with the project's pattern.
void init_logging(const LogOptions& options);

}  // namespace tlsbim

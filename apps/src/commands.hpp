// The tlsbim subcommands. Each returns the process exit code; errors are printed as one
// line "tlsbim: error: <reason>" on stderr.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "tlsbim/common/error.hpp"

namespace tlsbim::app {

struct GlobalOptions {
  bool quiet = false;
  bool verbose = false;
  int threads = 0;  // 0 = all cores
};

struct SimulateScanOptions {
  std::string scene = "living-room";
  std::string at;  // "x,y,z[,yaw_deg]"
  std::string out;
  std::optional<std::uint64_t> seed;
  std::optional<double> step_deg;  // overrides the scene's horizontal and vertical step
};

struct DemoOptions {
  std::string scene = "living-room";
  std::string out;  // default: tlsbim-demo-<scene>
  std::optional<std::uint64_t> seed;
  bool overwrite = false;
  std::optional<double> step_deg;
};

int run_scenes(const GlobalOptions& global);
int run_check_scene(const GlobalOptions& global, const std::string& file);
int run_simulate_scan(const GlobalOptions& global, const SimulateScanOptions& options);
int run_demo(const GlobalOptions& global, const DemoOptions& options);

// Prints "tlsbim: error: <message>" and returns exit code 1.
int fail(const Error& error);
int fail(const std::string& message);

}  // namespace tlsbim::app

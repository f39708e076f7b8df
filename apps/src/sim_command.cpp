// tlsbim sim: the scene's device simulators as real peers on real endpoints (SiteSimulators).
// Prints the endpoints as YAML a station config can include and runs until interrupted.
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>

#include "commands.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/simulators/site_simulators.hpp"

namespace tlsbim::app {

namespace fs = std::filesystem;

int run_sim(const GlobalOptions& global, const SimOptions& options) {
  auto path = sim::find_scene(options.scene);
  if (!path) return fail(path.error());
  auto scene = sim::load_scene(path.value());
  if (!scene) return fail(scene.error());
  if (Status s = apply_scanner_options(*scene, options.scanner_profile, std::nullopt); !s) return fail(s.error());
  sim::SiteSimulatorsConfig config;
  for (const auto& spec : options.faults) {
    if (Status s = sim::apply_fault_spec(spec, config.faults); !s) return fail(s.error());
  }
  config.dir = options.dir.empty() ? fs::temp_directory_path() / ("tlsbim-sim-" + std::to_string(::getpid())) : fs::path(options.dir);
  config.time_scale = options.time_scale;
  config.threads = global.threads;
  std::error_code ec;
  fs::create_directories(config.dir, ec);
  if (ec) return fail(config.dir.string() + ": cannot create: " + ec.message());

  // Block the stop signals before any thread starts, so that only sigwait below sees them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  auto site = sim::SiteSimulators::start(*scene, path.value(), config);
  if (!site) return fail(site.error());
  std::printf("# tlsbim sim: scene %s; stop with Ctrl-C\n%s# end of endpoints\n", scene->name.c_str(), site.value()->endpoints_yaml().c_str());
  std::fflush(stdout);

  if (options.duration_s > 0) {
    const timespec limit{static_cast<time_t>(options.duration_s),
                         static_cast<long>((options.duration_s - std::floor(options.duration_s)) * 1e9)};
    sigtimedwait(&stop_signals, nullptr, &limit);
  } else {
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
  }
  site.value().reset();
  if (options.dir.empty()) fs::remove_all(config.dir, ec);
  std::fprintf(stderr, "tlsbim sim: stopped\n");
  return 0;
}

}  // namespace tlsbim::app

// tlsbim scan --config C --out SESSION [--resume]: a scanning session through the devices a
// station config names — `tlsbim sim` in another terminal, or the hardware.
#include <cmath>
#include <cstdio>

#include "commands.hpp"
#include "device_factory.hpp"
#include "station_from_scene.hpp"
#include "scan_localiser.hpp"
#include "tlsbim/acquisition/scan_session.hpp"

namespace tlsbim::app {

int run_scan(const GlobalOptions& global, const ScanOptions& options) {
  auto config = acq::load_station_config(options.config);
  if (!config) return fail(config.error());
  if (Status s = complete_from_scene(config.value()); !s) return fail(s.error());
  acq::ScanSessionOptions session_options;
  session_options.resume = options.resume;
  session_options.quiet = global.quiet;
  ScanLocaliserConfig localiser_config;
  localiser_config.threads = global.threads;
  ScanLocaliser localiser(localiser_config);
  session_options.localise = [&](int station, const PointCloud& cloud, const Pose& prior) { return localiser.place(station, cloud, prior); };
  const auto devices = make_station_devices(config.value());
  auto summary = acq::run_scan_session(config.value(), options.out, *devices, session_options);
  if (!summary) return fail(summary.error());
  acq::print_summary(stdout, summary.value());
  std::printf("session: %s\n", options.out.c_str());
  return summary->failed == 0 ? 0 : 3;  // 3: the session finished, some stations failed (listed above)
}

}  // namespace tlsbim::app

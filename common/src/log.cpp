#include "tlsbim/common/log.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace tlsbim {

void init_logging(const LogOptions& options) {
  spdlog::drop("tlsbim");
  auto logger = spdlog::stderr_color_mt("tlsbim");
  logger->set_pattern("%^[%l]%$ %v");
  if (options.quiet) {
    logger->set_level(spdlog::level::warn);
  } else if (options.verbose) {
    logger->set_level(spdlog::level::debug);
  } else {
    logger->set_level(spdlog::level::info);
  }
  spdlog::set_default_logger(logger);
}

}  // namespace tlsbim

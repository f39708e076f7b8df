#include "tlsbim/common/log.hpp"

#include <spdlog/sinks/base_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include <mutex>

#include "tlsbim/common/progress.hpp"

namespace tlsbim {
namespace {

// The coloured stderr sink, written above the terminal's status line (a progress bar), so a
// log line never lands on the bar's line.
class AboveStatusSink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  AboveStatusSink() : inner_(std::make_shared<spdlog::sinks::stderr_color_sink_mt>()) {}
  void set_pattern_inner(const std::string& pattern) { inner_->set_pattern(pattern); }

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    TerminalStatus::of_stderr().above([&] {
      inner_->log(msg);
      inner_->flush();
    });
  }
  void flush_() override { inner_->flush(); }

 private:
  std::shared_ptr<spdlog::sinks::stderr_color_sink_mt> inner_;
};

}  // namespace

void init_logging(const LogOptions& options) {
  spdlog::drop("tlsbim");
  auto sink = std::make_shared<AboveStatusSink>();
  sink->set_pattern_inner("%^[%l]%$ %v");
  auto logger = std::make_shared<spdlog::logger>("tlsbim", sink);
  spdlog::register_logger(logger);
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

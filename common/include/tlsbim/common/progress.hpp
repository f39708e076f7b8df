// Progress for long work: a bar on stderr with count, percentage, rate and ETA when stderr
// is a terminal; silent otherwise (CI, pipes) or when asked to be quiet. Thread-safe.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdio>
#include <mutex>
#include <string>

namespace tlsbim {

struct ProgressOptions {
  bool quiet = false;            // --quiet
  std::FILE* stream = stderr;
  bool force_tty = false;        // draw even when the stream is not a terminal (tests)
  std::string unit = "items";    // shown in the rate, e.g. "rays"
  double redraw_interval_s = 0.1;
};

class ProgressReporter {
 public:
  ProgressReporter(std::string label, std::size_t total, ProgressOptions options = {});
  ~ProgressReporter();
  ProgressReporter(const ProgressReporter&) = delete;
  ProgressReporter& operator=(const ProgressReporter&) = delete;

  void advance(std::size_t n = 1);
  void set_label(std::string label);  // e.g. "station 3/5"
  void finish();                      // draws the final line once

  std::size_t done() const noexcept { return done_.load(); }
  bool drawing() const noexcept { return enabled_; }

  // The line drawn for a given state; pure, so it can be tested.
  static std::string format_line(const std::string& label, std::size_t done, std::size_t total,
                                 double elapsed_s, const std::string& unit, int bar_width = 28);

 private:
  void draw(bool final_line);

  std::string label_;
  std::size_t total_;
  ProgressOptions options_;
  bool enabled_;
  std::atomic<std::size_t> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  std::mutex draw_mutex_;
  bool finished_ = false;
};

}  // namespace tlsbim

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

// The status line at the bottom of a terminal: a progress bar draws it, and every log line is
// written above it (the line cleared first, redrawn after), so the two never share a line.
// There is one per process for stderr, since stderr is one terminal (of_stderr); streams that
// are not stderr get their own.
class TerminalStatus {
 public:
  static TerminalStatus& of_stderr();

  void show(std::FILE* stream, const std::string& line);  // replaces the status line
  void finish(std::FILE* stream, const std::string& line);  // the status line becomes a log line
  // Writes `write` (which prints whole lines) with the status line out of the way.
  template <class F>
  void above(F&& write) {
    std::lock_guard lock(mutex_);
    if (stream_ != nullptr) std::fputs("\r\033[2K", stream_);
    write();
    if (stream_ != nullptr) {
      std::fputs(line_.c_str(), stream_);
      std::fflush(stream_);
    }
  }

 private:
  std::mutex mutex_;
  std::FILE* stream_ = nullptr;  // where the status line is drawn now; nullptr: none
  std::string line_;
};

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
  void set_done(std::size_t done);     // an absolute count (a device reports how far it is)
  void set_total(std::size_t total);   // the work turned out larger or smaller than expected
  void restart_clock();                // the rate and ETA count from now (the work proper starts)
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
  std::atomic<std::size_t> total_;
  ProgressOptions options_;
  bool enabled_;
  std::atomic<std::size_t> done_{0};
  std::chrono::steady_clock::time_point start_;  // guarded by draw_mutex_
  std::chrono::steady_clock::time_point last_draw_;
  std::mutex draw_mutex_;
  bool finished_ = false;
};

}  // namespace tlsbim

#include "tlsbim/common/progress.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace tlsbim {
namespace {

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--";
  const auto total = static_cast<long>(s + 0.5);
  char buf[32];
  if (total >= 3600) {
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", total / 3600, (total / 60) % 60, total % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%02ld:%02ld", total / 60, total % 60);
  }
  return buf;
}

std::string format_rate(double per_s) {
  char buf[32];
  if (per_s >= 1e6) {
    std::snprintf(buf, sizeof buf, "%.2f M", per_s / 1e6);
  } else if (per_s >= 1e3) {
    std::snprintf(buf, sizeof buf, "%.1f k", per_s / 1e3);
  } else {
    std::snprintf(buf, sizeof buf, "%.1f ", per_s);
  }
  return buf;
}

}  // namespace

TerminalStatus& TerminalStatus::of_stderr() {
  static TerminalStatus status;  // stderr is one per process
  return status;
}

void TerminalStatus::show(std::FILE* stream, const std::string& line) {
  std::lock_guard lock(mutex_);
  stream_ = stream;
  line_ = line;
  std::fprintf(stream, "\r\033[2K%s", line.c_str());
  std::fflush(stream);
}

void TerminalStatus::finish(std::FILE* stream, const std::string& line) {
  std::lock_guard lock(mutex_);
  std::fprintf(stream, "\r\033[2K%s\n", line.c_str());
  std::fflush(stream);
  stream_ = nullptr;
  line_.clear();
}

ProgressReporter::ProgressReporter(std::string label, std::size_t total, ProgressOptions options)
    : label_(std::move(label)),
      total_(total),
      options_(std::move(options)),
      enabled_(!options_.quiet && options_.stream != nullptr &&
               (options_.force_tty || ::isatty(::fileno(options_.stream)) == 1)),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

ProgressReporter::~ProgressReporter() { finish(); }

void ProgressReporter::advance(std::size_t n) {
  done_.fetch_add(n, std::memory_order_relaxed);
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_draw_).count() < options_.redraw_interval_s) return;
  std::unique_lock lock(draw_mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  last_draw_ = now;
  draw(false);
}

void ProgressReporter::set_done(std::size_t done) {
  const std::size_t before = done_.load();
  if (done > before) advance(done - before);
}

void ProgressReporter::set_total(std::size_t total) { total_ = total; }

void ProgressReporter::restart_clock() {
  std::lock_guard lock(draw_mutex_);
  start_ = std::chrono::steady_clock::now();
}

void ProgressReporter::set_label(std::string label) {
  std::lock_guard lock(draw_mutex_);
  label_ = std::move(label);
}

void ProgressReporter::finish() {
  std::lock_guard lock(draw_mutex_);
  if (finished_) return;
  finished_ = true;
  if (enabled_) draw(true);
}

void ProgressReporter::draw(bool final_line) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const std::string line = format_line(label_, done_.load(), total_.load(), elapsed, options_.unit);
  TerminalStatus own;  // a stream other than stderr (a test's file) has no log lines above it
  TerminalStatus& status = options_.stream == stderr ? TerminalStatus::of_stderr() : own;
  if (final_line) status.finish(options_.stream, line);
  else status.show(options_.stream, line);
}

std::string ProgressReporter::format_line(const std::string& label, std::size_t done, std::size_t total,
                                          double elapsed_s, const std::string& unit, int bar_width) {
  const double fraction = total > 0 ? std::min(1.0, static_cast<double>(done) / static_cast<double>(total)) : 0.0;
  const int filled = static_cast<int>(fraction * bar_width + 0.5);
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(static_cast<std::size_t>(bar_width), '.');
  const double rate = elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0;
  const double eta = rate > 0 && total >= done ? static_cast<double>(total - done) / rate : -1.0;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s [%s] %3.0f%% %zu/%zu %s%s/s ETA %s", label.c_str(), bar.c_str(),
                100.0 * fraction, done, total, format_rate(rate).c_str(), unit.c_str(),
                format_duration(eta).c_str());
  return buf;
}

}  // namespace tlsbim

// Time as an injected dependency (issue 15): whoever waits, times out or backs off asks a
// Clock, so that production runs on the host's steady clock and tests on a virtual one that
// moves only when someone sleeps on it — the same seed then gives the same session, however
// loaded the machine is.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>

namespace tlsbim {

class Clock {
 public:
  using duration = std::chrono::steady_clock::duration;
  using time_point = std::chrono::steady_clock::time_point;

  virtual ~Clock() = default;
  virtual time_point now() const = 0;
  // Seconds since the Unix epoch, for time stamps in files (journal, session.json).
  virtual double unix_seconds() const = 0;
  virtual void sleep_for(duration d) = 0;
  // Waits on `changed` under `lock` until `done` holds or `timeout` passed; returns done().
  virtual bool wait_for(std::unique_lock<std::mutex>& lock, std::condition_variable& changed, duration timeout,
                        const std::function<bool()>& done) = 0;

  double seconds_since(time_point t0) const { return std::chrono::duration<double>(now() - t0).count(); }
};

// The host's clocks: std::chrono::steady_clock for intervals, system_clock for stamps.
class SteadyClock final : public Clock {
 public:
  time_point now() const override;
  double unix_seconds() const override;
  void sleep_for(duration d) override;
  bool wait_for(std::unique_lock<std::mutex>& lock, std::condition_variable& changed, duration timeout,
                const std::function<bool()>& done) override;
};

// Time that passes only when a caller sleeps or waits out a timeout: a sleep returns at once
// with the clock advanced by its duration; a wait whose condition does not hold advances by
// the whole timeout. Thread-safe; concurrent sleepers each advance it by their own duration.
class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(double unix_start_s = 1.7e9) : unix_start_s_(unix_start_s) {}
  time_point now() const override;
  double unix_seconds() const override;
  void sleep_for(duration d) override;
  bool wait_for(std::unique_lock<std::mutex>& lock, std::condition_variable& changed, duration timeout,
                const std::function<bool()>& done) override;
  void advance(duration d);
  duration elapsed() const;

 private:
  mutable std::mutex mutex_;
  duration elapsed_{0};
  double unix_start_s_;
};

}  // namespace tlsbim

#include "tlsbim/common/clock.hpp"

#include <thread>

namespace tlsbim {

Clock::time_point SteadyClock::now() const { return std::chrono::steady_clock::now(); }

double SteadyClock::unix_seconds() const {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

void SteadyClock::sleep_for(duration d) { std::this_thread::sleep_for(d); }

bool SteadyClock::wait_for(std::unique_lock<std::mutex>& lock, std::condition_variable& changed, duration timeout,
                           const std::function<bool()>& done) {
  return changed.wait_for(lock, timeout, done);
}

Clock::time_point VirtualClock::now() const { return time_point(elapsed()); }

double VirtualClock::unix_seconds() const { return unix_start_s_ + std::chrono::duration<double>(elapsed()).count(); }

void VirtualClock::sleep_for(duration d) { advance(d); }

bool VirtualClock::wait_for(std::unique_lock<std::mutex>&, std::condition_variable&, duration timeout,
                            const std::function<bool()>& done) {
  if (done()) return true;
  advance(timeout);
  return done();
}

void VirtualClock::advance(duration d) {
  if (d <= duration::zero()) return;
  std::lock_guard lock(mutex_);
  elapsed_ += d;
}

Clock::duration VirtualClock::elapsed() const {
  std::lock_guard lock(mutex_);
  return elapsed_;
}

}  // namespace tlsbim

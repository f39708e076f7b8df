// Time as an injected dependency (issue 15): whoever waits, times out, backs off or runs at a
// fixed rate asks a Clock, so that production runs on the host's steady clock and tests on a
// virtual one that moves only when someone sleeps on it — the same seed then gives the same
// session, however loaded the machine is.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>

namespace tlsbim {

// A periodic task started by Clock::every; destroying it stops the task (after a tick that
// is running has returned).
class Ticker {
 public:
  virtual ~Ticker() = default;
};

// A scope token from Clock::participate or Clock::hold; destroying it ends the scope.
class ClockScope {
 public:
  virtual ~ClockScope() = default;
};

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
  // Runs `tick` every `period` (first one period from now) until the Ticker is destroyed.
  // A device loop (a driver's command stream, a simulator's physics step) is a tick, so that
  // on a virtual clock it runs exactly when time passes it, in the order of its due time.
  // A tick must not sleep or wait on this clock.
  virtual std::unique_ptr<Ticker> every(duration period, std::function<void()> tick) = 0;
  // The calling thread takes part in the session's time: on a virtual clock time moves only
  // while every participant sleeps or waits on the clock, and one participant runs at a time,
  // so a participant's real work (a socket round trip, a disk write) takes no time and cannot
  // race another's. A thread that waits for a participant must do so on the clock (wait_for),
  // not in a bare join. A thread started by a participant takes a ticket from
  // expect_participant() before it starts and passes it here: it then runs first when its
  // creator next waits, whatever the host's scheduling (ParticipantThread does this).
  virtual std::unique_ptr<ClockScope> participate(std::uint64_t ticket = 0) = 0;
  virtual std::uint64_t expect_participant() = 0;
  // Time stands still while the returned token lives (a simulated device computing what it
  // would have done by then); the holder must not sleep or wait on this clock.
  virtual std::unique_ptr<ClockScope> hold() = 0;
  // Time moves while the returned token lives as if every participant waited, also those
  // blocked outside the clock: a simulated device that hangs (a stalled scanner head) while a
  // participant waits on it in socket I/O, so that the participants' clock-based timeouts run
  // out as they would. Whoever ends the hang (the abort that a timeout sends) ends the token
  // before it answers, so that time stops again at that simulated moment.
  virtual std::unique_ptr<ClockScope> pass_time() = 0;

  double seconds_since(time_point t0) const { return std::chrono::duration<double>(now() - t0).count(); }
};

// A thread that takes part in `clock` for its whole run (registered before the constructor
// returns, so no time passes unseen), and is joined on the clock: the joining participant lets
// time pass while the body finishes its sleeps. Destruction joins.
class ParticipantThread {
 public:
  ParticipantThread();
  ParticipantThread(Clock& clock, std::function<void()> body);
  ~ParticipantThread();
  ParticipantThread(ParticipantThread&&) = delete;
  ParticipantThread& operator=(ParticipantThread&&) = delete;
  bool joinable() const;
  void join();
  void start(Clock& clock, std::function<void()> body);  // after join() or default construction

 private:
  struct Run;
  std::unique_ptr<Run> run_;
};

// The host's clocks: std::chrono::steady_clock for intervals, system_clock for stamps; each
// ticker is a thread of its own that does not burst to catch up when it fell behind.
class SteadyClock final : public Clock {
 public:
  time_point now() const override;
  double unix_seconds() const override;
  void sleep_for(duration d) override;
  bool wait_for(std::unique_lock<std::mutex>& lock, std::condition_variable& changed, duration timeout,
                const std::function<bool()>& done) override;
  std::unique_ptr<Ticker> every(duration period, std::function<void()> tick) override;
  std::unique_ptr<ClockScope> participate(std::uint64_t ticket = 0) override;  // nothing to do: real time moves anyway
  std::uint64_t expect_participant() override { return 0; }
  std::unique_ptr<ClockScope> hold() override;  // likewise
  std::unique_ptr<ClockScope> pass_time() override;  // likewise
};

// Time that passes only when callers sleep or wait (a discrete-event clock). When every
// participant is blocked on it, the first blocked one (in the order they blocked) whose
// deadline has come or whose condition holds runs next, alone; when none can, time moves to
// the earliest of the deadlines and the tickers' due times, running the tickers on the way in
// order of due time (ties in the order they were started), conditions looked at after each.
// Nothing moves while the clock is held. A simulated device and its driver thus advance in
// lockstep, and the same inputs give the same session however loaded the machine is. A
// thread that never called participate() counts as a participant while it sleeps or waits,
// so one-thread tests need no setup. Thread-safe; time never goes back.
class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(double unix_start_s = 1.7e9);
  ~VirtualClock() override;
  time_point now() const override;
  double unix_seconds() const override;
  void sleep_for(duration d) override;
  bool wait_for(std::unique_lock<std::mutex>& lock, std::condition_variable& changed, duration timeout,
                const std::function<bool()>& done) override;
  std::unique_ptr<Ticker> every(duration period, std::function<void()> tick) override;
  std::unique_ptr<ClockScope> participate(std::uint64_t ticket = 0) override;
  std::uint64_t expect_participant() override;
  std::unique_ptr<ClockScope> hold() override;
  std::unique_ptr<ClockScope> pass_time() override;
  duration elapsed() const;

  struct State;

 private:
  // Blocks until time reaches `target` or `check` (when given) returns true; true: the check.
  bool block(duration target, const std::function<bool()>* check);
  std::shared_ptr<State> state_;
  double unix_start_s_;
};

}  // namespace tlsbim

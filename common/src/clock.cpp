#include "tlsbim/common/clock.hpp"

#include <algorithm>
#include <thread>
#include <vector>

namespace tlsbim {

// ---- ParticipantThread ----------------------------------------------------------------

struct ParticipantThread::Run {
  Clock* clock = nullptr;
  std::mutex mutex;
  std::condition_variable changed;
  bool finished = false;
  std::thread thread;
};

ParticipantThread::ParticipantThread() = default;

ParticipantThread::ParticipantThread(Clock& clock, std::function<void()> body) { start(clock, std::move(body)); }

ParticipantThread::~ParticipantThread() { join(); }

bool ParticipantThread::joinable() const { return run_ && run_->thread.joinable(); }

void ParticipantThread::start(Clock& clock, std::function<void()> body) {
  join();
  run_ = std::make_unique<Run>();
  run_->clock = &clock;
  Run& run = *run_;
  const std::uint64_t ticket = clock.expect_participant();
  run.thread = std::thread([&run, ticket, body = std::move(body)] {
    {
      const auto participant = run.clock->participate(ticket);
      body();
      std::lock_guard lock(run.mutex);
      run.finished = true;
    }
    run.changed.notify_all();
  });
}

void ParticipantThread::join() {
  if (!joinable()) return;
  {
    std::unique_lock lock(run_->mutex);
    while (!run_->finished) run_->clock->wait_for(lock, run_->changed, std::chrono::hours(1), [&] { return run_->finished; });
  }
  run_->thread.join();
  run_.reset();
}

// ---- SteadyClock ----------------------------------------------------------------------

Clock::time_point SteadyClock::now() const { return std::chrono::steady_clock::now(); }

double SteadyClock::unix_seconds() const {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

void SteadyClock::sleep_for(duration d) { std::this_thread::sleep_for(d); }

bool SteadyClock::wait_for(std::unique_lock<std::mutex>& lock, std::condition_variable& changed, duration timeout,
                           const std::function<bool()>& done) {
  return changed.wait_for(lock, timeout, done);
}

namespace {

class ThreadTicker final : public Ticker {
 public:
  ThreadTicker(Clock::duration period, std::function<void()> tick) : period_(period), tick_(std::move(tick)) {
    thread_ = std::thread([this] { run(); });
  }
  ~ThreadTicker() override {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }

 private:
  void run() {
    auto next = std::chrono::steady_clock::now();
    std::unique_lock lock(mutex_);
    for (;;) {
      next += period_;
      const auto now = std::chrono::steady_clock::now();
      if (next < now) next = now;  // fell behind: do not burst
      if (wake_.wait_until(lock, next, [&] { return stopping_; })) return;
      lock.unlock();
      tick_();
      lock.lock();
    }
  }
  const Clock::duration period_;
  const std::function<void()> tick_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace

std::unique_ptr<Ticker> SteadyClock::every(duration period, std::function<void()> tick) {
  return std::make_unique<ThreadTicker>(std::max(period, duration(1)), std::move(tick));
}

namespace {
struct NoScope final : ClockScope {};
}  // namespace

std::unique_ptr<ClockScope> SteadyClock::participate(std::uint64_t) { return std::make_unique<NoScope>(); }
std::unique_ptr<ClockScope> SteadyClock::hold() { return std::make_unique<NoScope>(); }
std::unique_ptr<ClockScope> SteadyClock::pass_time() { return std::make_unique<NoScope>(); }

// ---- VirtualClock ---------------------------------------------------------------------

struct VirtualClock::State {
  struct Task {
    std::uint64_t id = 0;
    duration period{};
    duration due{};
    std::function<void()> tick;
  };
  struct Sleeper {
    duration target{};
    const std::function<bool()>* check = nullptr;  // a wait's condition (taken with its lock)
    std::thread::id id = std::this_thread::get_id();
    std::uint64_t order = 0;  // when it blocked: who runs first among those that may
    bool woken = false;       // chosen to run
    bool result = false;      // its condition held
  };
  mutable std::mutex mutex;
  std::condition_variable changed;  // someone blocked or was woken, a hold ended, one left
  duration elapsed{0};
  std::vector<Task> tasks;
  std::uint64_t next_task = 1;
  std::uint64_t next_order = 1;
  std::vector<std::thread::id> participants;
  std::vector<Sleeper*> sleepers;
  int expected = 0;   // participants announced (expect_participant) and not yet arrived
  int holds = 0;
  int passes = 0;  // pass_time tokens live: ...
  std::vector<std::thread::id> away;  // ... and these participants, running as the first began, do not stop time
  bool scheduling = false;  // a thread chooses who runs or moves time (outside the lock)
  std::thread::id mover;    // the thread running a tick

  bool registered(std::thread::id id) const {
    return std::find(participants.begin(), participants.end(), id) != participants.end();
  }
  // Participants that run: neither blocked here nor chosen yet nor away, and the announced ones.
  std::size_t running() const {
    std::size_t blocked = 0;
    for (const Sleeper* s : sleepers) blocked += s->woken ? 0 : 1;
    return participants.size() - blocked - away.size() + static_cast<std::size_t>(expected);
  }
  // A thread that blocks here again is back in time (and counted among the sleepers).
  void back_from_away(std::thread::id id) {
    if (auto it = std::find(away.begin(), away.end(), id); it != away.end()) away.erase(it);
  }
  bool someone_woken() const {
    return std::any_of(sleepers.begin(), sleepers.end(), [](const Sleeper* s) { return s->woken; });
  }
  duration next_time() const {
    duration t = duration::max();
    for (const Sleeper* s : sleepers) t = std::min(t, s->target);
    for (const Task& task : tasks) t = std::min(t, task.due);
    return t;
  }
  bool schedule(std::unique_lock<std::mutex>& lock);
  // Blocks `me` (already in sleepers) until it is chosen to run, scheduling when it may.
  void wait_turn(std::unique_lock<std::mutex>& lock, Sleeper& me);
};

void VirtualClock::State::wait_turn(std::unique_lock<std::mutex>& lock, Sleeper& me) {
  changed.notify_all();
  while (!me.woken) {
    if (!scheduling && running() == 0 && !someone_woken()) {
      scheduling = true;
      const bool progressed = schedule(lock);
      scheduling = false;
      changed.notify_all();
      // Held and nobody may run: wait for the hold to end (or a change from outside).
      if (!progressed && !me.woken) changed.wait_for(lock, std::chrono::milliseconds(1));
      continue;
    }
    changed.wait(lock);
  }
  sleepers.erase(std::find(sleepers.begin(), sleepers.end(), &me));
}

// With every participant blocked: wake the first (in blocking order) that may run, else move
// time by one step; false when neither could be done (time held). Called with the lock held
// and `scheduling` set; the lock is let go while a condition is looked at or a tick runs
// (they take other locks), which `scheduling` covers.
bool VirtualClock::State::schedule(std::unique_lock<std::mutex>& lock) {
  std::vector<Sleeper*> in_order = sleepers;
  std::sort(in_order.begin(), in_order.end(), [](const Sleeper* a, const Sleeper* b) { return a->order < b->order; });
  for (Sleeper* s : in_order) {
    bool held = false;
    if (s->check) {
      lock.unlock();
      held = (*s->check)();
      lock.lock();
    }
    if (held || s->target <= elapsed) {
      s->woken = true;
      s->result = held;
      return true;
    }
  }
  if (holds > 0) return false;  // a simulated device computes: time stands until it is done
  if (next_time() == duration::max()) return false;  // nobody waits for a time, no ticker: nothing to move to
  const duration next = std::max(next_time(), elapsed);
  Task* due = nullptr;
  for (Task& t : tasks) {
    if (t.due <= next && (!due || t.due < due->due)) due = &t;
  }
  elapsed = next;
  if (!due) return true;
  due->due += due->period;
  const std::function<void()> tick = due->tick;
  mover = std::this_thread::get_id();
  lock.unlock();
  tick();  // it reads now() and may start or stop tickers
  lock.lock();
  mover = {};
  return true;
}

namespace {

class VirtualTicker final : public Ticker {
 public:
  VirtualTicker(std::shared_ptr<VirtualClock::State> state, std::uint64_t id) : state_(std::move(state)), id_(id) {}
  ~VirtualTicker() override {
    // A tick running in another thread finishes first; one running in this thread (a tick
    // that stops a ticker) cannot be waited for.
    std::unique_lock lock(state_->mutex);
    state_->changed.wait(lock, [&] { return state_->mover == std::thread::id() || state_->mover == std::this_thread::get_id(); });
    auto& tasks = state_->tasks;
    tasks.erase(std::remove_if(tasks.begin(), tasks.end(), [&](const auto& t) { return t.id == id_; }), tasks.end());
  }

 private:
  std::shared_ptr<VirtualClock::State> state_;
  std::uint64_t id_;
};

class Participation final : public ClockScope {
 public:
  explicit Participation(std::shared_ptr<VirtualClock::State> state) : state_(std::move(state)) {}
  ~Participation() override {
    {
      std::lock_guard lock(state_->mutex);
      auto& p = state_->participants;
      if (auto it = std::find(p.begin(), p.end(), id_); it != p.end()) p.erase(it);
      state_->back_from_away(id_);
    }
    state_->changed.notify_all();  // one fewer to wait for
  }

 private:
  std::shared_ptr<VirtualClock::State> state_;
  std::thread::id id_ = std::this_thread::get_id();
};

class TimeHold final : public ClockScope {
 public:
  explicit TimeHold(std::shared_ptr<VirtualClock::State> state) : state_(std::move(state)) {
    std::lock_guard lock(state_->mutex);
    ++state_->holds;
  }
  ~TimeHold() override {
    {
      std::lock_guard lock(state_->mutex);
      --state_->holds;
    }
    state_->changed.notify_all();
  }

 private:
  std::shared_ptr<VirtualClock::State> state_;
};

class TimePass final : public ClockScope {
 public:
  // The participants running now (neither blocked nor chosen to run) are away until they
  // next block on the clock.
  explicit TimePass(std::shared_ptr<VirtualClock::State> state) : state_(std::move(state)) {
    {
      std::lock_guard lock(state_->mutex);
      VirtualClock::State& st = *state_;
      if (st.passes++ == 0) {
        for (const std::thread::id id : st.participants) {
          const bool blocked = std::any_of(st.sleepers.begin(), st.sleepers.end(), [&](const auto* s) { return s->id == id; });
          if (!blocked) st.away.push_back(id);
        }
      }
    }
    state_->changed.notify_all();  // a blocked participant may schedule now
  }
  ~TimePass() override {
    std::lock_guard lock(state_->mutex);
    if (--state_->passes == 0) state_->away.clear();
  }

 private:
  std::shared_ptr<VirtualClock::State> state_;
};

}  // namespace

VirtualClock::VirtualClock(double unix_start_s) : state_(std::make_shared<State>()), unix_start_s_(unix_start_s) {}

VirtualClock::~VirtualClock() = default;

Clock::time_point VirtualClock::now() const { return time_point(elapsed()); }

double VirtualClock::unix_seconds() const { return unix_start_s_ + std::chrono::duration<double>(elapsed()).count(); }

void VirtualClock::sleep_for(duration d) {
  if (d <= duration::zero()) return;
  block(elapsed() + d, nullptr);
}

bool VirtualClock::wait_for(std::unique_lock<std::mutex>& lock, std::condition_variable&, duration timeout,
                            const std::function<bool()>& done) {
  if (done()) return true;
  if (timeout <= duration::zero()) return false;
  const duration deadline = elapsed() + timeout;
  lock.unlock();
  const std::function<bool()> check = [&] {
    std::lock_guard relock(*lock.mutex());
    return done();
  };
  const bool held = block(deadline, &check);
  lock.lock();
  return held || done();
}

bool VirtualClock::block(duration target, const std::function<bool()>* check) {
  State& st = *state_;
  std::unique_lock lock(st.mutex);
  const auto self = std::this_thread::get_id();
  const bool for_this_call = !st.registered(self);  // a participant while it waits
  if (for_this_call) st.participants.push_back(self);
  State::Sleeper me;
  me.target = target;
  me.check = check;
  me.order = st.next_order++;
  st.back_from_away(self);
  st.sleepers.push_back(&me);
  st.wait_turn(lock, me);
  if (for_this_call) {
    st.participants.erase(std::find(st.participants.begin(), st.participants.end(), self));
    st.changed.notify_all();
  }
  return me.result;
}

std::unique_ptr<Ticker> VirtualClock::every(duration period, std::function<void()> tick) {
  std::lock_guard lock(state_->mutex);
  State::Task task;
  task.id = state_->next_task++;
  task.period = std::max(period, duration(1));
  task.due = state_->elapsed + task.period;
  task.tick = std::move(tick);
  state_->tasks.push_back(std::move(task));
  return std::make_unique<VirtualTicker>(state_, state_->tasks.back().id);
}

std::uint64_t VirtualClock::expect_participant() {
  std::lock_guard lock(state_->mutex);
  ++state_->expected;
  return state_->next_order++;  // its place among those that block
}

std::unique_ptr<ClockScope> VirtualClock::participate(std::uint64_t ticket) {
  auto scope = std::make_unique<Participation>(state_);
  State& st = *state_;
  std::unique_lock lock(st.mutex);
  st.participants.push_back(std::this_thread::get_id());
  if (ticket == 0) return scope;  // the thread runs on, beside whoever else does
  // An announced thread: it waits for its turn, at the place its creator gave it.
  --st.expected;
  State::Sleeper me;
  me.target = st.elapsed;
  me.order = ticket;
  st.sleepers.push_back(&me);
  st.wait_turn(lock, me);
  return scope;
}

std::unique_ptr<ClockScope> VirtualClock::hold() { return std::make_unique<TimeHold>(state_); }
std::unique_ptr<ClockScope> VirtualClock::pass_time() { return std::make_unique<TimePass>(state_); }

Clock::duration VirtualClock::elapsed() const {
  std::lock_guard lock(state_->mutex);
  return state_->elapsed;
}

}  // namespace tlsbim

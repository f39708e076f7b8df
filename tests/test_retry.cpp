// The session's one retry rule (acquisition/retry.hpp) and the virtual clock it waits on:
// the failure class of each kind of error, the number of tries, and the exact back-off time.
#include <gtest/gtest.h>

#include <future>
#include <thread>
#include <vector>

#include "tlsbim/acquisition/retry.hpp"
#include "tlsbim/common/clock.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::acq {
namespace {

using std::chrono::milliseconds;

Error device(dev::DeviceErrc e) { return dev::device_error(e, "device"); }

TEST(VirtualClock, TimePassesOnlyWhenSomeoneWaits) {
  VirtualClock clock(1000.0);
  const Clock::time_point t0 = clock.now();
  EXPECT_EQ(clock.now(), t0);
  clock.sleep_for(milliseconds(250));
  EXPECT_EQ(clock.now() - t0, milliseconds(250));
  EXPECT_DOUBLE_EQ(clock.unix_seconds(), 1000.25);
  std::mutex m;
  std::condition_variable cv;
  std::unique_lock lock(m);
  EXPECT_TRUE(clock.wait_for(lock, cv, milliseconds(100), [] { return true; }));
  EXPECT_EQ(clock.now() - t0, milliseconds(250)) << "a condition that holds does not wait";
  EXPECT_FALSE(clock.wait_for(lock, cv, milliseconds(100), [] { return false; }));
  EXPECT_EQ(clock.now() - t0, milliseconds(350)) << "one that does not waits out the whole timeout";
}

// A participant blocked outside the clock (socket I/O on a hung device) stops time, unless the
// device lets time pass; once the pass ends, time stops again.
TEST(VirtualClock, APassLetsTimeMoveWhileAParticipantIsBusyOutsideIt) {
  VirtualClock clock;
  const auto me = clock.participate();  // this thread: busy in "I/O" below, never on the clock
  std::promise<void> slept;
  std::thread sleeper([&] {
    clock.sleep_for(milliseconds(300));
    slept.set_value();
  });
  auto done = slept.get_future();
  EXPECT_EQ(done.wait_for(milliseconds(200)), std::future_status::timeout) << "a running participant stops time";
  EXPECT_EQ(clock.elapsed(), Clock::duration::zero());
  {
    const auto pass = clock.pass_time();
    EXPECT_EQ(done.wait_for(std::chrono::seconds(10)), std::future_status::ready);
    EXPECT_EQ(clock.elapsed(), milliseconds(300));
  }
  sleeper.join();
  std::promise<void> slept_again;
  std::thread second([&] {
    clock.sleep_for(milliseconds(100));
    slept_again.set_value();
  });
  auto again = slept_again.get_future();
  EXPECT_EQ(again.wait_for(milliseconds(200)), std::future_status::timeout) << "the pass ended: time stands again";
  EXPECT_EQ(clock.elapsed(), milliseconds(300));
  clock.sleep_for(milliseconds(100));  // this thread waits on the clock: time moves for both
  EXPECT_EQ(again.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  second.join();
  EXPECT_EQ(clock.elapsed(), milliseconds(400));
}

TEST(FailureClass, DeviceErrorsRetryObstructionFailsTheStationTheRestTheSession) {
  for (auto e : {dev::DeviceErrc::timeout, dev::DeviceErrc::disconnected, dev::DeviceErrc::not_available, dev::DeviceErrc::bad_frame,
                 dev::DeviceErrc::protocol, dev::DeviceErrc::device_fault, dev::DeviceErrc::busy, dev::DeviceErrc::io}) {
    EXPECT_EQ(failure_class(device(e)), FailureClass::retry) << device(e).code.message();
  }
  EXPECT_EQ(failure_class(device(dev::DeviceErrc::obstructed)), FailureClass::fail_station);
  // An invalid scan program, a session store that cannot write.
  EXPECT_EQ(failure_class(make_error(Errc::invalid_argument, "TLS scan program: ...")), FailureClass::fail_session);
  EXPECT_EQ(failure_class(make_error(Errc::io_error, "scans/001.pcd: no space left")), FailureClass::fail_session);
  EXPECT_STREQ(failure_class_name(FailureClass::fail_station), "fail the station");
}

struct Tries {
  std::vector<Error> outcomes;  // what each try returns; past the end: success
  int tried = 0;
  std::vector<int> retries;     // the n passed to before_retry
};

Status attempt(Tries& t) {
  const auto k = static_cast<std::size_t>(t.tried++);
  if (k < t.outcomes.size()) return t.outcomes[k];
  return {};
}

const RetryPolicy kPolicy{3, Backoff{milliseconds(200), milliseconds(2000)}};

Status run(Tries& t, VirtualClock& clock, Status before = {}) {
  return with_retries(kPolicy, clock, [&] { return attempt(t); }, [&](int n, const Error&) {
    t.retries.push_back(n);
    return before;
  });
}

TEST(WithRetries, ARetryableErrorIsTriedAgainAfterTheBackoff) {
  VirtualClock clock;
  Tries t{{device(dev::DeviceErrc::timeout), device(dev::DeviceErrc::disconnected)}, 0, {}};
  const Clock::time_point t0 = clock.now();
  EXPECT_TRUE(run(t, clock));
  EXPECT_EQ(t.tried, 3);
  EXPECT_EQ(t.retries, (std::vector<int>{1, 2}));
  EXPECT_EQ(clock.now() - t0, milliseconds(200 + 400));  // Backoff: 200 ms, then doubled
}

TEST(WithRetries, SpentAttemptsReturnTheLastError) {
  VirtualClock clock;
  Tries t{{device(dev::DeviceErrc::timeout), device(dev::DeviceErrc::timeout), device(dev::DeviceErrc::busy)}, 0, {}};
  const Clock::time_point t0 = clock.now();
  const Status s = run(t, clock);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, dev::DeviceErrc::busy);
  EXPECT_EQ(t.tried, 3);
  EXPECT_EQ(clock.now() - t0, milliseconds(600)) << "no back-off after the last try";
}

TEST(WithRetries, AnErrorThatIsNotRetryableEndsAtOnce) {
  for (const Error& e : {device(dev::DeviceErrc::obstructed), make_error(Errc::invalid_argument, "TLS scan program: bad")}) {
    VirtualClock clock;
    Tries t{{e}, 0, {}};
    const Clock::time_point t0 = clock.now();
    const Status s = run(t, clock);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, e.code);
    EXPECT_EQ(t.tried, 1);
    EXPECT_TRUE(t.retries.empty());
    EXPECT_EQ(clock.now(), t0);
  }
}

TEST(WithRetries, AFailingPreparationForTheRetryEndsTheLoopWithItsError) {
  VirtualClock clock;
  Tries t{{device(dev::DeviceErrc::timeout)}, 0, {}};
  const Status s = run(t, clock, make_error(Errc::io_error, "journal.jsonl: no space left"));
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, Errc::io_error);
  EXPECT_EQ(t.tried, 1);
}

TEST(WithRetries, ResultsCarryTheirValue) {
  VirtualClock clock;
  int calls = 0;
  Result<int> r = with_retries(kPolicy, clock, [&]() -> Result<int> {
    if (++calls < 2) return device(dev::DeviceErrc::timeout);
    return 42;
  }, [](int, const Error&) { return Status{}; });
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, 42);
  EXPECT_EQ(calls, 2);
}

}  // namespace
}  // namespace tlsbim::acq

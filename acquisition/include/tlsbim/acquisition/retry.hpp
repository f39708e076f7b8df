// The one retry rule of the scan session (issue 15): every error has a failure class, and a
// step is tried again only while its class is `retry` and its attempts last, waiting the
// policy's back-off on the injected clock between tries. A step that still fails ends its
// station (`fail_station`: the session goes on) or the session (`fail_session`: nothing more
// could be kept or done, e.g. the store refused or the config asks for what no device can do).
#pragma once

#include <chrono>

#include "tlsbim/common/backoff.hpp"
#include "tlsbim/common/clock.hpp"
#include "tlsbim/common/error.hpp"

namespace tlsbim::acq {

enum class FailureClass {
  retry,         // a link or an answer that may come back: try again, then fail the station
  fail_station,  // trying again at this station is pointless; the next may work
  fail_session,  // no station can succeed: stop the session, keeping what it has
};

// Device errors retry, except an obstructed base (the same leg meets the same wall); an
// invalid request (Errc::invalid_argument: a scan program the unit cannot run) and every
// error of the session store fail the session.
FailureClass failure_class(const Error& error);
const char* failure_class_name(FailureClass c);

struct RetryPolicy {
  int attempts = 3;  // per step, the first try included
  Backoff backoff{std::chrono::milliseconds(200), std::chrono::milliseconds(2000)};  // before each retry
};

// Runs `attempt` (returning Status or Result<T>) until it succeeds, fails with a class other
// than retry, or policy.attempts tries are spent; the last outcome is returned. Before retry
// n (1 for the first) `before_retry(n, error)` runs (journal it, drop the link; an error of
// its own ends the loop), then the clock sleeps policy.backoff.delay(n).
template <class Attempt, class BeforeRetry>
auto with_retries(const RetryPolicy& policy, Clock& clock, Attempt&& attempt, BeforeRetry&& before_retry) -> decltype(attempt()) {
  for (int n = 1;; ++n) {
    auto outcome = attempt();
    if (outcome || n >= policy.attempts || failure_class(outcome.error()) != FailureClass::retry) return outcome;
    if (Status s = before_retry(n, outcome.error()); !s) return s.error();
    clock.sleep_for(policy.backoff.delay(n));
  }
}

}  // namespace tlsbim::acq

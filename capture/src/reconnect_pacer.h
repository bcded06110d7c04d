// Paces the attempts to find a vanished device (a camera, the sync box) again: one attempt per
// interval, waiting in short sleeps so that the owning thread still sees a stop request promptly.
#pragma once

#include <algorithm>
#include <chrono>
#include <thread>

namespace mimic::capture {

class ReconnectPacer {
 public:
  explicit ReconnectPacer(double interval_s)
      : interval_(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(interval_s))) {}

  // True when an attempt is due, and the next one an interval away; otherwise sleeps at most
  // 50 ms and returns false.
  bool AttemptDue() {
    const Clock::time_point now = Clock::now();
    if (now < next_attempt_) {
      std::this_thread::sleep_for(
          std::min<Clock::duration>(next_attempt_ - now, std::chrono::milliseconds(50)));
      return false;
    }
    next_attempt_ = now + interval_;
    return true;
  }
  // The device was just lost: the first attempt waits a whole interval.
  void Lost() { next_attempt_ = Clock::now() + interval_; }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::duration interval_;
  Clock::time_point next_attempt_ = Clock::now();
};

}  // namespace mimic::capture

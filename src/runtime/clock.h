// One time source for the runtime, simulated or wall, so the same code runs
// in `sensvla drive` (SimClock, advanced by the simulation loop) and live
// (SystemClock), and tests are deterministic.
//
// Units: int64 nanoseconds throughout. The clock's time base must be the
// one of the message stamps the runtime compares against (SPEC §1: ROS
// time): simulated time in the closed loop, ROS (system) time live.
// SteadyClock is monotonic but has another base; it measures durations
// (benchmarks, inference time) and serves waits that have no stamp to meet.
//
// Every wait in the runtime carries a Deadline taken from a Clock:
//
//   Deadline d = Deadline::after(clock, 50'000'000);     // 50 ms from now
//   bool got = wait_until(clock, cv, lock, d, [&] { return ready; });
//
// wait_until re-checks the predicate and the clock in slices: a wall clock
// sleeps the remaining time (re-measured after each wake-up, so a jump of
// the system clock shortens or lengthens a wait but never makes it endless);
// a SimClock, whose time only moves when another thread advances it, is
// polled every millisecond of wall time.
//
// Threading: now_ns() may be called from any thread. SimClock::advance/set
// are for the one thread that drives the simulation.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace sensvla::runtime {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual int64_t now_ns() const noexcept = 0;
  // Longest wall time (ns) one wait slice may sleep when `remaining_ns` of
  // this clock's time are left before a deadline.
  virtual int64_t wait_slice_ns(int64_t remaining_ns) const noexcept = 0;
};

// Simulated time, advanced by hand. Starts at `start_ns`.
class SimClock final : public Clock {
 public:
  explicit SimClock(int64_t start_ns = 0) : now_(start_ns) {}
  int64_t now_ns() const noexcept override { return now_.load(std::memory_order_acquire); }
  void advance(int64_t dt_ns) noexcept { now_.fetch_add(dt_ns, std::memory_order_acq_rel); }
  void set(int64_t t_ns) noexcept { now_.store(t_ns, std::memory_order_release); }
  int64_t wait_slice_ns(int64_t) const noexcept override { return 1'000'000; }

 private:
  std::atomic<int64_t> now_;
};

// Monotonic wall time (std::chrono::steady_clock), ns since an unspecified epoch.
class SteadyClock final : public Clock {
 public:
  int64_t now_ns() const noexcept override;
  int64_t wait_slice_ns(int64_t remaining_ns) const noexcept override { return remaining_ns; }
};

// ROS time on a live machine (std::chrono::system_clock), ns since the Unix epoch.
class SystemClock final : public Clock {
 public:
  int64_t now_ns() const noexcept override;
  int64_t wait_slice_ns(int64_t remaining_ns) const noexcept override { return remaining_ns; }
};

struct Deadline {
  int64_t at_ns = 0;  // in the time base of the clock it was taken from
  static Deadline after(const Clock& clock, int64_t dt_ns) noexcept { return {clock.now_ns() + dt_ns}; }
  bool passed(const Clock& clock) const noexcept { return clock.now_ns() >= at_ns; }
  int64_t remaining_ns(const Clock& clock) const noexcept { return at_ns - clock.now_ns(); }
};

// Waits on `cv` (with `lock` held, as std::condition_variable wants) until
// pred() is true or the deadline has passed; returns pred(). Never waits
// without a deadline.
template <class Pred>
bool wait_until(const Clock& clock, std::condition_variable& cv, std::unique_lock<std::mutex>& lock,
                const Deadline& deadline, Pred pred) {
  while (!pred()) {
    const int64_t remaining = deadline.remaining_ns(clock);
    if (remaining <= 0) return pred();
    const int64_t slice = std::max<int64_t>(1, std::min(remaining, clock.wait_slice_ns(remaining)));
    cv.wait_for(lock, std::chrono::nanoseconds(slice));
  }
  return true;
}

}  // namespace sensvla::runtime

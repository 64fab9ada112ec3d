// The clock interface and deadline-bounded waits (runtime/clock.h), and the
// triple-buffer handoff between the inference and control threads
// (runtime/handoff.h).
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "runtime/clock.h"
#include "runtime/handoff.h"

namespace sensvla::runtime {
namespace {

TEST(Clock, SimClockMovesOnlyWhenAdvanced) {
  SimClock clock(1'000);
  EXPECT_EQ(clock.now_ns(), 1'000);
  EXPECT_EQ(clock.now_ns(), 1'000);
  clock.advance(40'000'000);
  EXPECT_EQ(clock.now_ns(), 40'001'000);
  clock.set(5);
  EXPECT_EQ(clock.now_ns(), 5);
  const Deadline d = Deadline::after(clock, 10);
  EXPECT_EQ(d.at_ns, 15);
  EXPECT_FALSE(d.passed(clock));
  EXPECT_EQ(d.remaining_ns(clock), 10);
  clock.advance(10);
  EXPECT_TRUE(d.passed(clock));
}

TEST(Clock, WallClocksAdvance) {
  SteadyClock steady;
  SystemClock system;
  const int64_t s0 = steady.now_ns(), w0 = system.now_ns();
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  EXPECT_GE(steady.now_ns() - s0, 2'000'000);
  EXPECT_GT(system.now_ns(), w0);
  EXPECT_GT(w0, 1'600'000'000'000'000'000);  // ROS time: after 2020
}

TEST(Clock, SteadyWaitEndsAtItsDeadline) {
  SteadyClock clock;
  std::mutex m;
  std::condition_variable cv;
  std::unique_lock<std::mutex> lock(m);
  const int64_t start = clock.now_ns();
  const bool got = wait_until(clock, cv, lock, Deadline::after(clock, 20'000'000), [] { return false; });
  const int64_t waited = clock.now_ns() - start;
  EXPECT_FALSE(got);
  EXPECT_GE(waited, 20'000'000);
  EXPECT_LT(waited, 2'000'000'000);
}

TEST(Clock, SimWaitEndsWhenSimulatedTimePassesTheDeadline) {
  SimClock clock(0);
  std::mutex m;
  std::condition_variable cv;
  std::thread driver([&] {
    for (int i = 0; i < 10; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      clock.advance(10'000'000);
    }
  });
  std::unique_lock<std::mutex> lock(m);
  const bool got = wait_until(clock, cv, lock, Deadline{50'000'000}, [] { return false; });
  EXPECT_FALSE(got);
  EXPECT_GE(clock.now_ns(), 50'000'000);
  lock.unlock();
  driver.join();
}

TEST(Clock, WaitReturnsAsSoonAsThePredicateHolds) {
  SimClock clock(0);  // never advanced: only the predicate can end the wait
  std::mutex m;
  std::condition_variable cv;
  bool ready = false;
  std::thread producer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::lock_guard<std::mutex> g(m);
    ready = true;
    cv.notify_one();
  });
  std::unique_lock<std::mutex> lock(m);
  EXPECT_TRUE(wait_until(clock, cv, lock, Deadline{1'000'000'000}, [&] { return ready; }));
  lock.unlock();
  producer.join();
}

struct Tagged {
  int64_t seq = 0;
  std::array<int64_t, 32> copies{};  // all equal to seq in a value written whole
};

TEST(Handoff, NewestWinsAndNothingIsTorn) {
  LatestSlot<Tagged> slot;
  EXPECT_EQ(slot.take(), nullptr);
  slot.write_slot().seq = 1;
  EXPECT_FALSE(slot.publish());
  slot.write_slot().seq = 2;
  EXPECT_TRUE(slot.publish());  // 1 was never taken
  const Tagged* t = slot.take();
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->seq, 2);
  EXPECT_EQ(slot.take(), nullptr);
  EXPECT_EQ(slot.overwritten(), 1);

  constexpr int64_t kValues = 200'000;
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (int64_t v = 3; v < kValues; ++v) {
      Tagged& w = slot.write_slot();
      w.seq = v;
      w.copies.fill(v);
      (void)slot.publish();
    }
    done = true;
  });
  int64_t last = 2, taken = 0;
  bool torn = false, backwards = false;
  while (!done || taken == 0) {
    if (const Tagged* r = slot.take()) {
      ++taken;
      for (int64_t c : r->copies) torn = torn || c != r->seq;
      backwards = backwards || r->seq <= last;
      last = r->seq;
    }
  }
  producer.join();
  if (const Tagged* r = slot.take()) last = r->seq;
  EXPECT_FALSE(torn);
  EXPECT_FALSE(backwards);
  EXPECT_EQ(last, kValues - 1);  // the newest is never lost
}

}  // namespace
}  // namespace sensvla::runtime

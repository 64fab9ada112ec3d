// The windowed latency estimate (runtime/latency.h) and the machine's rate
// and range limits and controlled stop (runtime/limits.h), whose defaults
// must be the simulated machine's (sim/machine.h).
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "runtime/latency.h"
#include "runtime/limits.h"
#include "sim/machine.h"

namespace sensvla::runtime {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr double kDt = 0.04;

TEST(Latency, NearestRankQuantileOfTheWindow) {
  LatencyEstimator est(20, 0.9);
  EXPECT_EQ(est.estimate_ns(), 0);
  est.add(1000 * kMs);  // cold start, held apart
  for (int v = 1; v <= 20; ++v) est.add(v * kMs);
  EXPECT_EQ(est.estimate_ns(), 18 * kMs);  // ceil(0.9 * 20) = 18th smallest
  LatencyEstimator median(5, 0.5);
  median.add(0);
  for (int v : {50, 10, 40, 20, 30}) median.add(v);
  EXPECT_EQ(median.estimate_ns(), 30);  // ceil(2.5) = 3rd of 10..50
  EXPECT_EQ(median.last_ns(), 30);
  EXPECT_EQ(median.samples(), 6);
}

TEST(Latency, ColdStartSampleLeavesWithTheFirstWarmOne) {
  LatencyEstimator est;
  est.add(2500 * kMs);  // the first inference: lazy init, allocator warm-up
  EXPECT_EQ(est.estimate_ns(), 2500 * kMs);
  est.add(110 * kMs);
  EXPECT_EQ(est.estimate_ns(), 110 * kMs);
  for (int i = 0; i < 5; ++i) est.add(100 * kMs);
  EXPECT_EQ(est.estimate_ns(), 110 * kMs);
}

TEST(Latency, RecoversAfterASpike) {
  LatencyEstimator est(20, 0.9);
  est.add(0);
  for (int i = 0; i < 20; ++i) est.add(100 * kMs);
  ASSERT_EQ(est.estimate_ns(), 100 * kMs);
  // Three slow inferences (more than 10 % of the window) raise the p90 ...
  for (int i = 0; i < 3; ++i) est.add(900 * kMs);
  EXPECT_EQ(est.estimate_ns(), 900 * kMs);
  // ... until the window has moved past two of them: 18 chunks later.
  int recovered_after = -1;
  for (int i = 1; i <= 40 && recovered_after < 0; ++i) {
    est.add(100 * kMs);
    if (est.estimate_ns() == 100 * kMs) recovered_after = i;
  }
  EXPECT_EQ(recovered_after, 18);
}

TEST(Latency, BadWindowOrQuantileIsBadInput) {
  EXPECT_THROW(LatencyEstimator(0), Error);
  EXPECT_THROW(LatencyEstimator(LatencyEstimator::kMaxWindow + 1), Error);
  EXPECT_THROW(LatencyEstimator(20, 0), Error);
  EXPECT_THROW(LatencyEstimator(20, 1.5), Error);
  EXPECT_THROW(LatencyEstimator(20, NAN), Error);
  EXPECT_NO_THROW(LatencyEstimator(20, 1.0));
}

TEST(Limits, DefaultsAreTheSimulatedMachines) {
  const sim::MachineParams p;
  const MachineLimits l;
  EXPECT_EQ(l.max_speed, p.max_speed);
  EXPECT_EQ(l.max_reverse, p.max_reverse);
  EXPECT_EQ(l.max_accel, p.max_accel);
  EXPECT_EQ(l.max_decel, p.max_decel);
  EXPECT_EQ(l.max_articulation, p.max_articulation);
  EXPECT_EQ(l.max_articulation_rate, p.max_articulation_rate);
  EXPECT_EQ(l.max_boom_rate, p.boom_max_rate);
  EXPECT_EQ(l.max_bucket_rate, p.bucket_max_rate);
  EXPECT_EQ(l.stop_decel, 1.5);  // SPEC §10
  EXPECT_LE(l.stop_decel, l.max_decel);
}

TEST(Limits, SpeedSlewsWithAccelerationAndDeceleration) {
  const MachineLimits l;
  EXPECT_NEAR(slew_speed(0, 5, l.max_accel, l.max_decel, kDt), 0.048, 1e-12);
  EXPECT_NEAR(slew_speed(5, 0, l.max_accel, l.max_decel, kDt), 4.9, 1e-12);
  EXPECT_NEAR(slew_speed(-2, 0, l.max_accel, l.max_decel, kDt), -1.9, 1e-12);
  EXPECT_NEAR(slew_speed(0, -3, l.max_accel, l.max_decel, kDt), -0.048, 1e-12);
  EXPECT_DOUBLE_EQ(slew_speed(2, 2.01, l.max_accel, l.max_decel, kDt), 2.01);
  // Through zero: brake 0.05 m/s (0.02 s at 2.5), then accelerate 0.02 s at 1.2.
  EXPECT_NEAR(slew_speed(0.05, -1, l.max_accel, l.max_decel, kDt), -0.024, 1e-12);
  EXPECT_NEAR(slew_speed(-0.05, 1, l.max_accel, l.max_decel, kDt), 0.024, 1e-12);
}

TEST(Limits, CommandsStayInRangeAndRate) {
  const MachineLimits l;
  CommandValues prev;
  const CommandValues want{9, 2, 1, -3};
  for (int i = 0; i < 400; ++i) {
    const CommandValues next = limit_command(want, prev, kDt, l);
    EXPECT_LE(next.vx - prev.vx, l.max_accel * kDt + 1e-12);
    EXPECT_LE(std::abs(next.articulation - prev.articulation), l.max_articulation_rate * kDt + 1e-12);
    EXPECT_LE(next.vx, l.max_speed);
    EXPECT_LE(next.articulation, l.max_articulation);
    EXPECT_DOUBLE_EQ(next.boom_rate, l.max_boom_rate);
    EXPECT_DOUBLE_EQ(next.bucket_rate, -l.max_bucket_rate);
    prev = next;
  }
  EXPECT_DOUBLE_EQ(prev.vx, l.max_speed);
  EXPECT_DOUBLE_EQ(prev.articulation, l.max_articulation);
  // Reverse and full lock the other way.
  for (int i = 0; i < 400; ++i) {
    const CommandValues next = limit_command({-9, -2, 0, 0}, prev, kDt, l);
    // Braking from forward at up to max_decel, then reverse at up to max_accel.
    EXPECT_LE(prev.vx - next.vx, (prev.vx > 0 ? l.max_decel : l.max_accel) * kDt + 1e-12);
    prev = next;
  }
  EXPECT_DOUBLE_EQ(prev.vx, -l.max_reverse);
  EXPECT_DOUBLE_EQ(prev.articulation, -l.max_articulation);
  // A non-finite request keeps the speed and steering, zeroes the rates.
  const CommandValues kept = limit_command({NAN, INFINITY, NAN, NAN}, {1, 0.2, 0.1, 0.1}, kDt, l);
  EXPECT_DOUBLE_EQ(kept.vx, 1);
  EXPECT_DOUBLE_EQ(kept.articulation, 0.2);
  EXPECT_DOUBLE_EQ(kept.boom_rate, 0);
  EXPECT_DOUBLE_EQ(kept.bucket_rate, 0);
}

TEST(Limits, StopRampRespects1_5MetresPerSecondSquared) {
  const MachineLimits l;
  for (double v0 : {3.0, -2.0, 0.01}) {
    SCOPED_TRACE(v0);
    CommandValues c{v0, 0.35, 0.2, -0.5};
    int ticks = 0;
    while (c.vx != 0 && ticks < 1000) {
      const CommandValues next = stop_command(c, kDt, l);
      EXPECT_LE(std::abs(next.vx - c.vx) / kDt, 1.5 + 1e-9);
      EXPECT_LE(std::abs(next.vx), std::abs(c.vx));
      EXPECT_DOUBLE_EQ(next.articulation, 0.35);  // held
      EXPECT_DOUBLE_EQ(next.boom_rate, 0);
      EXPECT_DOUBLE_EQ(next.bucket_rate, 0);
      c = next;
      ++ticks;
    }
    const int expected = static_cast<int>(std::ceil(std::abs(v0) / (1.5 * kDt) - 1e-9));
    EXPECT_GE(ticks, expected);
    EXPECT_LE(ticks, expected + 1);  // rounding of the 0.06 m/s steps
  }
  // Out-of-range steering is held at the limit.
  EXPECT_DOUBLE_EQ(stop_command({0, 2, 0, 0}, kDt, l).articulation, l.max_articulation);
}

}  // namespace
}  // namespace sensvla::runtime

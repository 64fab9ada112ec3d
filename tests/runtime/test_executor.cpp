// Chunk executors (runtime/executor.h): interpolation between strided
// steps, receding switch ticks, ensemble weights, skipping a late chunk's
// past steps by timestamp, the cold start from standstill, newest
// observation wins, rtc's prefix, and continuity across chunk switches for
// a smooth underlying trajectory (no step back, no stutter).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "core/error.h"
#include "runtime/executor.h"

namespace sensvla::runtime {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kTick = 40 * kMs;
constexpr int64_t kStep = 200 * kMs;

ExecutorConfig config(ExecutorKind kind, int receding_steps = 1, double m = 0.01) {
  ExecutorConfig c;
  c.kind = kind;
  c.receding_steps = receding_steps;
  c.ensemble_m = m;
  return c;
}

// Chunk from t0 with step k = f(t0 + k·S).
Chunk chunk_of(int64_t obs, const std::function<Action(int64_t)>& f, int64_t label_obs = -1) {
  Chunk c;
  c.obs_stamp_ns = label_obs < 0 ? obs : label_obs;
  c.steps = 10;
  for (int k = 0; k < c.steps; ++k) c.actions[static_cast<size_t>(k)] = f(obs + k * kStep);
  return c;
}

Chunk constant_chunk(int64_t obs, double v) {
  return chunk_of(obs, [v](int64_t) { return Action{v, v, v, v, v, v}; });
}

// Step k, component c = 10 k + c.
Chunk ramp_chunk(int64_t obs) {
  Chunk c;
  c.obs_stamp_ns = obs;
  for (int k = 0; k < c.steps; ++k) {
    for (int j = 0; j < kActionSize; ++j) c.actions[static_cast<size_t>(k)][j] = 10.0 * k + j;
  }
  return c;
}

double act(Executor& e, int64_t t, int component = kVx) {
  Action a;
  EXPECT_TRUE(e.action_at(t, &a));
  return a[component];
}

TEST(Executor, InterpolatesLinearlyBetweenStridedSteps) {
  for (ExecutorKind kind : {ExecutorKind::Receding, ExecutorKind::Ensemble, ExecutorKind::Rtc}) {
    SCOPED_TRACE(executor_kind_name(kind));
    auto e = Executor::make(config(kind));
    Action a;
    EXPECT_FALSE(e->action_at(0, &a));  // nothing offered: no plan
    ASSERT_TRUE(e->offer(ramp_chunk(0)));
    for (int tick = 0; tick <= 12; ++tick) {
      ASSERT_TRUE(e->action_at(tick * kTick, &a));
      const double u = tick / 5.0;  // 5 ticks per step
      for (int j = 0; j < kActionSize; ++j) EXPECT_NEAR(a[j], 10 * u + j, 1e-12) << "tick " << tick;
    }
    EXPECT_DOUBLE_EQ(act(*e, 9 * kStep), 90);      // the last step
    EXPECT_DOUBLE_EQ(act(*e, 9 * kStep + 1), 90);  // held after it
    EXPECT_DOUBLE_EQ(act(*e, 30 * kStep, kBucketRate), 95);
  }
}

// Offers a chunk labelled with its tick at every tick (no latency); returns
// the label executed at each tick.
std::vector<int> executed_labels(ExecutorKind kind, int receding_steps, int ticks) {
  auto e = Executor::make(config(kind, receding_steps));
  std::vector<int> labels;
  for (int tick = 0; tick < ticks; ++tick) {
    EXPECT_TRUE(e->offer(constant_chunk(tick * kTick, tick)));
    labels.push_back(static_cast<int>(act(*e, tick * kTick)));
  }
  return labels;
}

TEST(Executor, RecedingSwitchesEveryKStridedSteps) {
  const std::vector<int> k1 = executed_labels(ExecutorKind::Receding, 1, 16);
  EXPECT_EQ(k1, (std::vector<int>{0, 0, 0, 0, 0, 5, 5, 5, 5, 5, 10, 10, 10, 10, 10, 15}));
  const std::vector<int> k2 = executed_labels(ExecutorKind::Receding, 2, 21);
  for (int tick = 0; tick < 21; ++tick) EXPECT_EQ(k2[static_cast<size_t>(tick)], tick / 10 * 10) << tick;
  const std::vector<int> rtc = executed_labels(ExecutorKind::Rtc, 1, 8);
  EXPECT_EQ(rtc, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
}

TEST(Executor, RecedingWaitsForANewerChunkAndTakesItAtItsFirstTick) {
  auto e = Executor::make(config(ExecutorKind::Receding, 1));
  ASSERT_TRUE(e->offer(ramp_chunk(0)));
  for (int tick = 0; tick < 8; ++tick) EXPECT_NEAR(act(*e, tick * kTick), 10 * tick / 5.0, 1e-12);  // beyond K: goes on
  Chunk next = constant_chunk(5 * kTick, 7);
  ASSERT_TRUE(e->offer(next));
  EXPECT_DOUBLE_EQ(act(*e, 8 * kTick), 7);
  EXPECT_EQ(e->counters().adopted, 2);
}

TEST(Executor, EnsembleWeightsFollowACTWithTheOldestAtIndexZero) {
  const double values[3] = {1, 2, 4};
  for (double m : {0.01, 0.5, 0.0, -0.5}) {
    SCOPED_TRACE(m);
    auto e = Executor::make(config(ExecutorKind::Ensemble, 1, m));
    ASSERT_TRUE(e->offer(constant_chunk(0, values[0])));
    (void)act(*e, 0);
    ASSERT_TRUE(e->offer(constant_chunk(40 * kMs, values[1])));
    ASSERT_TRUE(e->offer(constant_chunk(80 * kMs, values[2])));
    double num = 0, den = 0;
    for (int i = 0; i < 3; ++i) {
      num += std::exp(-m * i) * values[i];
      den += std::exp(-m * i);
    }
    Action a;
    ASSERT_TRUE(e->action_at(80 * kMs, &a));
    for (int j = 0; j < kActionSize; ++j) EXPECT_NEAR(a[j], num / den, 1e-12);
    const double mean = 7.0 / 3;
    if (m > 0) {
      EXPECT_LT(a[0], mean);  // the oldest weighted more
    } else if (m < 0) {
      EXPECT_GT(a[0], mean);
    } else {
      EXPECT_NEAR(a[0], mean, 1e-12);
    }
    // The first chunk ends at 1.8 s, the second at 1.84 s: at 1.86 s only the third covers.
    EXPECT_DOUBLE_EQ(act(*e, 1860 * kMs), 4);
    // Nothing covers: the newest holds its last step.
    EXPECT_DOUBLE_EQ(act(*e, 5000 * kMs), 4);
  }
}

TEST(Executor, LateChunkPassedStepsAreSkippedByTimestamp) {
  for (ExecutorKind kind : {ExecutorKind::Receding, ExecutorKind::Ensemble, ExecutorKind::Rtc}) {
    SCOPED_TRACE(executor_kind_name(kind));
    auto e = Executor::make(config(kind, 1, 0.0));
    ASSERT_TRUE(e->offer(constant_chunk(0, 100)));
    for (int tick = 0; tick < 10; ++tick) (void)act(*e, tick * kTick);
    // Observed at 100 ms, here at 400 ms (300 ms of inference): steps 0 and 1 have passed.
    ASSERT_TRUE(e->offer(ramp_chunk(100 * kMs)));
    const double a = act(*e, 400 * kMs);
    if (kind == ExecutorKind::Ensemble) {
      EXPECT_NEAR(a, (100 + 15) / 2.0, 1e-12);  // m = 0: the mean of 100 and the new chunk's 15
    } else {
      EXPECT_NEAR(a, 15, 1e-12);  // u = (400 − 100) / 200 = 1.5
    }
  }
  // A chunk whose last step has passed never runs.
  auto e = Executor::make(config(ExecutorKind::Receding));
  ASSERT_TRUE(e->offer(constant_chunk(0, 1)));
  (void)act(*e, 0);
  ASSERT_TRUE(e->offer(constant_chunk(100 * kMs, 2)));  // last step at 1.9 s
  EXPECT_DOUBLE_EQ(act(*e, 2500 * kMs), 1);
  EXPECT_EQ(e->counters().expired, 1);
}

TEST(Executor, ColdStartFromStandstillRunsTheFirstChunkFromStepZero) {
  // vx from rest: 0, 0.5, 1.0, ... Inference took 2 s (a cold start).
  auto from_rest = [](int64_t obs) {
    Chunk c;
    c.obs_stamp_ns = obs;
    for (int k = 0; k < c.steps; ++k) c.actions[static_cast<size_t>(k)][kVx] = 0.5 * k;
    return c;
  };
  for (ExecutorKind kind : {ExecutorKind::Receding, ExecutorKind::Ensemble, ExecutorKind::Rtc}) {
    SCOPED_TRACE(executor_kind_name(kind));
    auto e = Executor::make(config(kind));
    ASSERT_TRUE(e->offer(from_rest(0)));
    const int64_t arrival = 2000 * kMs;
    EXPECT_DOUBLE_EQ(act(*e, arrival), 0);  // not step 9 (4.5 m/s): nothing skipped
    EXPECT_DOUBLE_EQ(act(*e, arrival + kStep), 0.5);
    EXPECT_DOUBLE_EQ(act(*e, arrival + 2 * kStep + kTick), 1.1);
    EXPECT_EQ(e->counters().cold_starts, 1);
    // Warm: a chunk observed 1 s before it arrives is skipped by timestamp.
    ASSERT_TRUE(e->offer(from_rest(arrival + 2 * kStep)));
    if (kind != ExecutorKind::Ensemble) {
      EXPECT_DOUBLE_EQ(act(*e, arrival + 2 * kStep + 1000 * kMs), 2.5);  // step 5
    }
    // After a stop (reset), the next chunk is a cold start again.
    e->reset();
    EXPECT_TRUE(e->idle());
    ASSERT_TRUE(e->offer(from_rest(5000 * kMs)));
    EXPECT_DOUBLE_EQ(act(*e, 6500 * kMs), 0);
    EXPECT_EQ(e->counters().cold_starts, 2);
  }
}

TEST(Executor, NewestObservationWins) {
  auto e = Executor::make(config(ExecutorKind::Receding));
  EXPECT_TRUE(e->offer(constant_chunk(100, 1)));
  EXPECT_FALSE(e->offer(constant_chunk(50, 2)));   // older observation
  EXPECT_FALSE(e->offer(constant_chunk(100, 3)));  // the same observation
  Chunk bad = constant_chunk(200, 4);
  bad.steps = 0;
  EXPECT_FALSE(e->offer(bad));
  bad.steps = kMaxChunkSteps + 1;
  EXPECT_FALSE(e->offer(bad));
  EXPECT_EQ(e->counters().refused, 4);
  EXPECT_EQ(e->counters().offered, 1);
  EXPECT_DOUBLE_EQ(act(*e, 100), 1);
  // Two chunks between ticks: the newer one is executed.
  auto rtc = Executor::make(config(ExecutorKind::Rtc));
  ASSERT_TRUE(rtc->offer(constant_chunk(0, 1)));
  ASSERT_TRUE(rtc->offer(constant_chunk(10, 2)));
  EXPECT_DOUBLE_EQ(act(*rtc, 40 * kMs), 2);
}

TEST(Executor, RtcPrefixIsThePlanDuringTheNextInference) {
  auto e = Executor::make(config(ExecutorKind::Rtc));
  Action prefix[kMaxChunkSteps];
  EXPECT_EQ(e->prefix(0, 250 * kMs, prefix, kMaxChunkSteps), 0);  // no plan: unguided
  ASSERT_TRUE(e->offer(ramp_chunk(0)));
  (void)act(*e, 0);
  // A new chunk observed at 400 ms, expected 250 ms later: steps at 400 and
  // 600 ms execute before it arrives (d = ceil(250 / 200) = 2).
  ASSERT_EQ(e->prefix(400 * kMs, 250 * kMs, prefix, kMaxChunkSteps), 2);
  EXPECT_DOUBLE_EQ(prefix[0][kVx], 20);
  EXPECT_DOUBLE_EQ(prefix[1][kVx], 30);
  EXPECT_DOUBLE_EQ(prefix[1][kBucketRate], 35);
  EXPECT_EQ(e->prefix(400 * kMs, 200 * kMs, prefix, kMaxChunkSteps), 1);
  EXPECT_EQ(e->prefix(400 * kMs, 201 * kMs, prefix, kMaxChunkSteps), 2);
  EXPECT_EQ(e->prefix(400 * kMs, 0, prefix, kMaxChunkSteps), 0);
  EXPECT_EQ(e->prefix(400 * kMs, 5000 * kMs, prefix, 3), 3);
  // The next D ticks of the plan are what the executor then executes.
  Action ahead[5];
  ASSERT_EQ(e->plan_ticks(400 * kMs, 5, ahead), 5);
  for (int j = 1; j <= 5; ++j) {
    EXPECT_NEAR(ahead[j - 1][kVx], 20 + 2.0 * j, 1e-12);
    EXPECT_DOUBLE_EQ(ahead[j - 1][kVx], act(*e, 400 * kMs + j * kTick));
  }
}

TEST(Executor, RecedingPlanIncludesAQueuedChunkPastTheSwitch) {
  auto e = Executor::make(config(ExecutorKind::Receding, 1));
  ASSERT_TRUE(e->offer(constant_chunk(0, 1)));
  (void)act(*e, 0);
  ASSERT_TRUE(e->offer(ramp_chunk(100 * kMs)));  // queued: the switch is at 200 ms
  Action a;
  ASSERT_TRUE(e->plan_at(160 * kMs, &a));
  EXPECT_DOUBLE_EQ(a[kVx], 1);
  ASSERT_TRUE(e->plan_at(240 * kMs, &a));
  EXPECT_NEAR(a[kVx], 7, 1e-12);  // u = 0.7
  EXPECT_DOUBLE_EQ(act(*e, 200 * kMs), 5);
}

// A smooth trajectory of every component (t in seconds) and bounds of its
// first and second derivatives.
Action smooth(double t) {
  return {1.5 + 0.8 * std::sin(0.9 * t), 0.3 * std::sin(0.5 * t + 0.3), 0.5 * t + 0.1 * std::sin(t),
          0.2 * std::cos(0.4 * t), 0.2 * std::cos(0.7 * t), 0.1 * std::sin(1.1 * t)};
}
constexpr Action kMaxSlope = {0.72, 0.15, 0.6, 0.08, 0.14, 0.11};
constexpr Action kMaxCurvature = {0.648, 0.075, 0.1, 0.032, 0.098, 0.121};

struct Trace {
  std::vector<Action> commands;
  std::vector<double> times;
};

// A chunk observed every 3 ticks; inference latency cycles through 2, 5, 3
// and 4 ticks (80-200 ms). `mislabel` stamps each chunk with its arrival
// instead of its observation: a runtime that ignores the observation time
// and starts every chunk at step 0 when it comes.
Trace drive(ExecutorKind kind, bool mislabel) {
  constexpr int kLatencyTicks[4] = {2, 5, 3, 4};
  auto e = Executor::make(config(kind, 1));
  Trace run;
  const auto f = [](int64_t t) { return smooth(static_cast<double>(t) * 1e-9); };
  int next = 0;  // the next chunk to arrive
  for (int tick = 2; tick <= 250; ++tick) {
    const int64_t now = tick * kTick;
    while (3 * next + kLatencyTicks[next % 4] == tick) {
      const int64_t obs = 3 * next * kTick;
      EXPECT_TRUE(e->offer(chunk_of(obs, f, mislabel ? now : obs)));
      ++next;
    }
    Action a;
    EXPECT_TRUE(e->action_at(now, &a));
    run.commands.push_back(a);
    run.times.push_back(static_cast<double>(now) * 1e-9);
  }
  return run;
}

TEST(Executor, NoStepBackOrStutterAcrossChunkSwitches) {
  const double s = 0.2;  // step, s
  for (ExecutorKind kind : {ExecutorKind::Receding, ExecutorKind::Ensemble, ExecutorKind::Rtc}) {
    SCOPED_TRACE(executor_kind_name(kind));
    const Trace run = drive(kind, false);
    double worst_jump = 0;
    for (size_t i = 0; i < run.commands.size(); ++i) {
      if (run.times[i] < 2.0) continue;  // the cold-start chunk (anchored at its arrival, 80 ms) has left by 1.88 s
      const Action truth = smooth(run.times[i]);
      for (int c = 0; c < kActionSize; ++c) {
        // Linear interpolation error: at most S^2/8 max|f''|; blends stay within it.
        const double interp = s * s / 8 * kMaxCurvature[c] + 1e-12;
        EXPECT_LE(std::abs(run.commands[i][c] - truth[c]), interp) << "t " << run.times[i] << " c " << c;
        if (i == 0 || run.times[i - 1] < 2.0) continue;
        const double step = run.commands[i][c] - run.commands[i - 1][c];
        EXPECT_LE(std::abs(step), kMaxSlope[c] * 0.04 + 2 * interp) << "t " << run.times[i] << " c " << c;
        worst_jump = std::max(worst_jump, std::abs(step) - kMaxSlope[c] * 0.04);
      }
      // dx is increasing everywhere (f' >= 0.4): the command never steps back.
      if (i > 0 && run.times[i - 1] >= 2.0) {
        EXPECT_GT(run.commands[i][kDx], run.commands[i - 1][kDx]) << run.times[i];
      }
    }
  }
  // The same check catches a runtime that starts each chunk at step 0 on
  // arrival: where the latency grows from one chunk to the next, the
  // command goes back by the difference.
  const Trace naive = drive(ExecutorKind::Rtc, true);
  int back_steps = 0;
  double vx_jump = 0;
  for (size_t i = 1; i < naive.commands.size(); ++i) {
    if (naive.times[i - 1] < 2.0) continue;
    back_steps += naive.commands[i][kDx] < naive.commands[i - 1][kDx];
    vx_jump = std::max(vx_jump, std::abs(naive.commands[i][kVx] - naive.commands[i - 1][kVx]));
  }
  EXPECT_GE(back_steps, 10);
  EXPECT_GT(vx_jump, kMaxSlope[kVx] * 0.04 + 2 * 0.2 * 0.2 / 8 * kMaxCurvature[kVx]);
}

TEST(Executor, KindsAndConfigErrors) {
  EXPECT_EQ(parse_executor_kind("receding"), ExecutorKind::Receding);
  EXPECT_EQ(parse_executor_kind("ensemble"), ExecutorKind::Ensemble);
  EXPECT_EQ(parse_executor_kind("rtc"), ExecutorKind::Rtc);
  try {
    (void)parse_executor_kind("act");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), Error::Kind::BadInput);
    EXPECT_STREQ(e.what(), "--executor: unknown executor 'act' (expected receding, ensemble or rtc)");
  }
  ExecutorConfig bad;
  bad.receding_steps = -1;
  EXPECT_THROW(Executor::make(bad), Error);
  bad = ExecutorConfig{};
  bad.stride_ticks = 0;
  EXPECT_THROW(Executor::make(bad), Error);
  bad = ExecutorConfig{};
  bad.kind = ExecutorKind::Ensemble;
  bad.ensemble_m = NAN;
  EXPECT_THROW(Executor::make(bad), Error);
}

}  // namespace
}  // namespace sensvla::runtime

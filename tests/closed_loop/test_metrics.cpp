// Closed-loop metrics on hand-made traces with known answers.
#include <gtest/gtest.h>

#include <cmath>

#include "closed_loop/metrics.h"

namespace sensvla::loop {
namespace {

PlannedPath straight(double t0, double x0, double y0, double dirx, double diry, double speed, int steps = 10) {
  PlannedPath p;
  p.t0_s = t0;
  p.points.push_back({x0, y0});
  for (int k = 0; k < steps; ++k) {
    p.points.push_back({p.points.back().x + dirx * speed * p.step_s, p.points.back().y + diry * speed * p.step_s});
    p.vx.push_back(speed);
  }
  return p;
}

TEST(ClosedLoopMetrics, PathIsInterpolatedAndClamped) {
  const PlannedPath p = straight(1.0, 0, 0, 1, 0, 2.0);  // 0.4 m per 0.2 s step
  EXPECT_NEAR(p.at(1.1).x, 0.2, 1e-12);
  EXPECT_NEAR(p.at(0.5).x, 0.0, 1e-12);   // before t0: the first point
  EXPECT_NEAR(p.at(10.0).x, 4.0, 1e-12);  // past the end: the last
  EXPECT_NEAR(p.direction(1.3).x, 1.0, 1e-12);
}

TEST(ClosedLoopMetrics, BoundaryJumpAndCosine) {
  const PlannedPath a = straight(0.0, 0, 0, 1, 0, 1.0);
  // The same motion started 0.3 m to the side: a 0.3 m jump, same direction.
  const PlannedPath b = straight(0.4, 0.4, 0.3, 1, 0, 1.0);
  Boundary j = compare_plans(a, b, 0.4);
  EXPECT_NEAR(j.jump_m, 0.3, 1e-12);
  EXPECT_NEAR(j.cosine, 1.0, 1e-12);
  // A plan turning by 90 degrees at the switch.
  const PlannedPath c = straight(0.4, 0.4, 0.0, 0, 1, 1.0);
  j = compare_plans(a, c, 0.4);
  EXPECT_NEAR(j.jump_m, 0.0, 1e-12);
  EXPECT_TRUE(j.both_moving);
  EXPECT_NEAR(j.cosine, 0.0, 1e-12);
  // Standing still: no direction to compare.
  const PlannedPath still = straight(0.4, 0.4, 0.0, 1, 0, 0.0);
  EXPECT_FALSE(compare_plans(a, still, 0.4).both_moving);
}

TEST(ClosedLoopMetrics, ChunkAccelerationAndJerk) {
  PlannedPath p = straight(0, 0, 0, 1, 0, 1.0);
  p.vx[3] = 1.5;  // +0.5 m/s over one 0.2 s step, back the next
  EXPECT_NEAR(chunk_acceleration(p), 2.5, 1e-12);
  // vx = t^2 sampled every 0.04 s: the second difference is 2 everywhere.
  std::vector<double> v;
  for (int i = 0; i < 50; ++i) v.push_back((0.04 * i) * (0.04 * i));
  EXPECT_NEAR(second_difference_rms(v, 0.04), 2.0, 1e-9);
  EXPECT_EQ(second_difference_rms({1, 2}, 0.04), 0.0);
}

TEST(ClosedLoopMetrics, DeviationFromReferencePolyline) {
  const std::vector<Point2> reference = {{0, 0}, {10, 0}};
  EXPECT_NEAR(mean_deviation({{1, 1}, {5, -1}, {9, 2}}, reference), (1 + 1 + 2) / 3.0, 1e-12);
  EXPECT_NEAR(mean_deviation({{-3, 4}}, reference), 5.0, 1e-12);  // beyond the end: to the end point
  EXPECT_EQ(mean_deviation({}, reference), 0.0);
}

TEST(ClosedLoopMetrics, QuantileInterpolates) {
  EXPECT_EQ(quantile({}, 0.5), -1);
  EXPECT_NEAR(quantile({3, 1, 2, 4}, 0.5), 2.5, 1e-12);
  EXPECT_NEAR(quantile({1, 2, 3, 4, 5}, 0.99), 4.96, 1e-12);
}

TEST(ClosedLoopMetrics, CyclesNeedAFillThenADumpOnTarget) {
  const std::vector<EventMark> events = {
      {"fill", 10, false, 2.0}, {"dump", 20, true, 2.0},   // a cycle, done at 20 s
      {"dump", 25, true, 0.5},                              // no fill before: not a cycle
      {"fill", 30, false, 2.0}, {"dump", 40, false, 2.0},   // dumped beside the truck
      {"fill", 45, false, 2.0}, {"dump", 50, true, 2.0}};   // a cycle at 50 s
  const auto cycles = completed_cycles(events);
  ASSERT_EQ(cycles.size(), 2u);
  EXPECT_EQ(cycles[1], 50);
  EXPECT_NEAR(mean_cycle_s(cycles), 25.0, 1e-12);
  EXPECT_EQ(mean_cycle_s({}), -1);
}

}  // namespace
}  // namespace sensvla::loop

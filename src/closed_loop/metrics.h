// Closed-loop metrics (SPEC §10 closed_loop.json, issue "Metrics"), as pure
// functions of an episode's traces so each is tested on hand-made traces.
//
// Traces are sampled once per control tick (40 ms). Positions are the
// machine's base_link in the site (world) frame, metres; a chunk's path is
// its (dx, dy) running sum rotated from base_link at its observation time
// into the world frame.
//
// Smoothness, as deployment guides for chunked policies measure it:
//  - chunk acceleration: within each executed chunk, the largest
//    |vx_{k+1} − vx_k| / S over its steps (m/s²); the episode reports the
//    largest over chunks;
//  - boundary jump: at every tick a new chunk takes over, the distance
//    between where the old plan and the new plan put the machine at that
//    time (m), from their predicted paths; the episode reports the largest;
//  - boundary direction: the cosine between the old and new plan's velocity
//    directions at that time (1 = no turn); the episode reports the smallest
//    (over boundaries where both move, |v| > 0.1 m/s);
//  - command jerk: RMS of the second difference of the commanded vx per
//    tick² (m/s³).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace sensvla::loop {

struct Point2 {
  double x = 0, y = 0;
};

// A chunk's predicted path in the world frame: poses at t0 + k·S, k = 0..steps.
struct PlannedPath {
  double t0_s = 0, step_s = 0.2;
  std::vector<Point2> points;  // steps + 1
  std::vector<double> vx;      // steps: commanded vx per step
  // Position at time t (linear between points, clamped at the ends).
  Point2 at(double t) const;
  // Unit direction of travel at time t; (0, 0) when the segment has no length.
  Point2 direction(double t) const;
};

struct Boundary {
  double jump_m = 0;
  double cosine = 1;
  bool both_moving = false;
};
// The old and new plan compared at time t (a chunk switch).
Boundary compare_plans(const PlannedPath& old_plan, const PlannedPath& new_plan, double t);

// Largest |vx_{k+1} − vx_k| / step_s of one plan (m/s²).
double chunk_acceleration(const PlannedPath& plan);

// RMS of the second difference of `values` sampled every dt (units / s²); 0 below 3 samples.
double second_difference_rms(const std::vector<double>& values, double dt);

// Mean distance from each point of `path` to the polyline `reference` (m);
// 0 when either is empty.
double mean_deviation(const std::vector<Point2>& path, const std::vector<Point2>& reference);

// The q-quantile (0..1) of `values` by linear interpolation; -1 when empty.
double quantile(std::vector<double> values, double q);

// Loading cycles: a fill event followed by a dump on target. `events` as
// (kind, t, on_target) in time order; returns the dump times of completed cycles.
struct EventMark {
  std::string kind;  // fill | dump | collision | tunnel_exit
  double t = 0;
  bool on_target = false;
  double m3 = 0;
};
std::vector<double> completed_cycles(const std::vector<EventMark>& events);
// Mean time per cycle: from the episode start to the first dump, then
// between dumps; -1 without a cycle.
double mean_cycle_s(const std::vector<double>& dump_times);

}  // namespace sensvla::loop

// Closed-loop metrics (see metrics.h).
#include "closed_loop/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sensvla::loop {

Point2 PlannedPath::at(double t) const {
  if (points.empty()) return {};
  const double u = (t - t0_s) / step_s;
  if (u <= 0) return points.front();
  const size_t k = static_cast<size_t>(std::floor(u));
  if (k + 1 >= points.size()) return points.back();
  const double f = u - static_cast<double>(k);
  return {points[k].x + f * (points[k + 1].x - points[k].x), points[k].y + f * (points[k + 1].y - points[k].y)};
}

Point2 PlannedPath::direction(double t) const {
  if (points.size() < 2) return {};
  const double u = std::max(0.0, (t - t0_s) / step_s);
  const size_t k = std::min(static_cast<size_t>(std::floor(u)), points.size() - 2);
  const double dx = points[k + 1].x - points[k].x, dy = points[k + 1].y - points[k].y;
  const double n = std::hypot(dx, dy);
  if (n < 1e-9) return {};
  return {dx / n, dy / n};
}

Boundary compare_plans(const PlannedPath& old_plan, const PlannedPath& new_plan, double t) {
  Boundary b;
  const Point2 a = old_plan.at(t), c = new_plan.at(t);
  b.jump_m = std::hypot(a.x - c.x, a.y - c.y);
  const Point2 da = old_plan.direction(t), dc = new_plan.direction(t);
  // Moving: the segment at t advances more than 0.1 m/s × step.
  auto moving = [&](const PlannedPath& p) {
    if (p.points.size() < 2) return false;
    const double u = std::max(0.0, (t - p.t0_s) / p.step_s);
    const size_t k = std::min(static_cast<size_t>(std::floor(u)), p.points.size() - 2);
    return std::hypot(p.points[k + 1].x - p.points[k].x, p.points[k + 1].y - p.points[k].y) > 0.1 * p.step_s;
  };
  b.both_moving = moving(old_plan) && moving(new_plan);
  b.cosine = b.both_moving ? da.x * dc.x + da.y * dc.y : 1.0;
  return b;
}

double chunk_acceleration(const PlannedPath& plan) {
  double worst = 0;
  for (size_t k = 0; k + 1 < plan.vx.size(); ++k) worst = std::max(worst, std::fabs(plan.vx[k + 1] - plan.vx[k]) / plan.step_s);
  return worst;
}

double second_difference_rms(const std::vector<double>& v, double dt) {
  if (v.size() < 3) return 0;
  double sum = 0;
  for (size_t i = 2; i < v.size(); ++i) {
    const double d2 = (v[i] - 2 * v[i - 1] + v[i - 2]) / (dt * dt);
    sum += d2 * d2;
  }
  return std::sqrt(sum / static_cast<double>(v.size() - 2));
}

namespace {

double distance_to_segment(Point2 p, Point2 a, Point2 b) {
  const double vx = b.x - a.x, vy = b.y - a.y;
  const double len2 = vx * vx + vy * vy;
  double u = len2 > 0 ? ((p.x - a.x) * vx + (p.y - a.y) * vy) / len2 : 0;
  u = std::clamp(u, 0.0, 1.0);
  return std::hypot(p.x - (a.x + u * vx), p.y - (a.y + u * vy));
}

}  // namespace

double mean_deviation(const std::vector<Point2>& path, const std::vector<Point2>& reference) {
  if (path.empty() || reference.empty()) return 0;
  double sum = 0;
  for (const Point2& p : path) {
    double best = std::hypot(p.x - reference[0].x, p.y - reference[0].y);
    for (size_t i = 0; i + 1 < reference.size(); ++i) best = std::min(best, distance_to_segment(p, reference[i], reference[i + 1]));
    sum += best;
  }
  return sum / static_cast<double>(path.size());
}

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return -1;
  std::sort(values.begin(), values.end());
  const double pos = q * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (pos - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

std::vector<double> completed_cycles(const std::vector<EventMark>& events) {
  std::vector<double> dumps;
  bool filled = false;
  for (const EventMark& e : events) {
    if (e.kind == "fill") filled = true;
    if (e.kind == "dump") {
      if (filled && e.on_target) dumps.push_back(e.t);
      filled = false;
    }
  }
  return dumps;
}

double mean_cycle_s(const std::vector<double>& dump_times) {
  if (dump_times.empty()) return -1;
  return dump_times.back() / static_cast<double>(dump_times.size());
}

}  // namespace sensvla::loop

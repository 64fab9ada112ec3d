// Rate and range limits of limits.h.
#include "runtime/limits.h"

#include <algorithm>
#include <cmath>

namespace sensvla::runtime {
namespace {

double toward(double from, double to, double max_step) {
  if (to > from) return std::min(to, from + max_step);
  return std::max(to, from - max_step);
}

double clamp_or_keep(double want, double prev, double lo, double hi) {
  return std::isfinite(want) ? std::clamp(want, lo, hi) : prev;
}

}  // namespace

double slew_speed(double prev, double want, double accel, double decel, double dt) noexcept {
  double v = prev, time = dt;
  // Braking phase: |v| shrinks toward want, or toward 0 when want lies on
  // the other side of zero.
  const bool shrinking = (v > 0 && want < v) || (v < 0 && want > v);
  if (shrinking) {
    const double target = (v > 0) == (want > 0) ? want : 0.0;
    const double needed = std::abs(target - v) / decel;
    if (needed > time) return toward(v, target, decel * time);
    v = target;
    time -= needed;
  }
  return toward(v, want, accel * time);
}

CommandValues limit_command(const CommandValues& want, const CommandValues& prev, double dt,
                            const MachineLimits& limits) noexcept {
  CommandValues out;
  const double vx = clamp_or_keep(want.vx, prev.vx, -limits.max_reverse, limits.max_speed);
  out.vx = slew_speed(prev.vx, vx, limits.max_accel, limits.max_decel, dt);
  const double art =
      clamp_or_keep(want.articulation, prev.articulation, -limits.max_articulation, limits.max_articulation);
  out.articulation = toward(prev.articulation, art, limits.max_articulation_rate * dt);
  out.boom_rate = clamp_or_keep(want.boom_rate, 0.0, -limits.max_boom_rate, limits.max_boom_rate);
  out.bucket_rate = clamp_or_keep(want.bucket_rate, 0.0, -limits.max_bucket_rate, limits.max_bucket_rate);
  return out;
}

CommandValues stop_command(const CommandValues& prev, double dt, const MachineLimits& limits) noexcept {
  CommandValues out;
  out.vx = toward(std::isfinite(prev.vx) ? prev.vx : 0.0, 0.0, limits.stop_decel * dt);
  out.articulation = std::isfinite(prev.articulation)
                         ? std::clamp(prev.articulation, -limits.max_articulation, limits.max_articulation)
                         : 0.0;
  return out;
}

}  // namespace sensvla::runtime

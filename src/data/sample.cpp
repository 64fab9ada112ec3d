// State, history and action chunk of a sample (see sample.h).
#include "data/sample.h"

#include <algorithm>

#include "data/sync.h"

namespace sensvla::data {

namespace {

// Bracketing samples of t and the fraction between them; clamped outside.
struct Bracket {
  size_t a = 0, b = 0;
  double u = 0;
};

Bracket bracket(const std::vector<int64_t>& stamps, int64_t t) {
  const size_t n = stamps.size();
  const size_t hi = static_cast<size_t>(std::lower_bound(stamps.begin(), stamps.end(), t) - stamps.begin());
  if (hi == 0) return {0, 0, 0};
  if (hi == n) return {n - 1, n - 1, 0};
  const double span = static_cast<double>(stamps[hi] - stamps[hi - 1]);
  return {hi - 1, hi, span > 0 ? static_cast<double>(t - stamps[hi - 1]) / span : 0.0};
}

}  // namespace

Pose odom_pose_at(const Recording& r, int64_t t) {
  const Bracket k = bracket(r.odom.stamps, t);
  return interpolate(r.odom.values[k.a].pose, r.odom.values[k.b].pose, k.u);
}

std::array<float, kStateDim> state_at(const Recording& r, int64_t t) {
  std::array<float, kStateDim> s{};
  const Bracket k = bracket(r.odom.stamps, t);
  const OdomValue& a = r.odom.values[k.a];
  const OdomValue& b = r.odom.values[k.b];
  s[0] = static_cast<float>(a.vx + k.u * (b.vx - a.vx));
  s[1] = static_cast<float>(a.yaw_rate + k.u * (b.yaw_rate - a.yaw_rate));
  for (int i = 0; i < Topics::kImus; ++i) {
    // Nearest, not interpolated: at 100 Hz the nearest sample is <= 5 ms
    // away and stays a real measurement (its noise is the sensor's).
    const ImuValue& v = r.imu[i].values[nearest(r.imu[i].stamps, t)];
    for (int j = 0; j < 3; ++j) {
      s[2 + 6 * i + j] = static_cast<float>(v.accel[j]);
      s[5 + 6 * i + j] = static_cast<float>(v.gyro[j]);
    }
  }
  return s;
}

std::string prompt_at(const Recording& r, int64_t t0) {
  const int64_t i = last_at_or_before(r.prompt.stamps, t0);
  return i < 0 ? std::string() : r.prompt.values[i];
}

void assemble_lowdim(const Recording& r, int64_t t0, const DataConfig& c, Sample* out, bool with_actions) {
  const int64_t dt = tick_ns(c);
  out->sequence = r.name;
  out->task_group = r.task_group;
  out->t0_ns = t0;
  out->prompt = prompt_at(r, t0);
  out->state = state_at(r, t0);
  out->history.assign(size_t{static_cast<size_t>(c.history_length)} * kStateDim, 0.f);
  out->history_keep.assign(c.history_length, 1);
  out->history_present = true;
  for (int k = c.history_length; k >= 1; --k) {
    const auto s = state_at(r, t0 - int64_t{k} * c.history_stride * dt);
    std::copy(s.begin(), s.end(), out->history.begin() + (c.history_length - k) * kStateDim);
  }
  out->actions.clear();
  if (with_actions) assemble_actions(r, t0, c, out);
  out->normalized = false;
}

void assemble_actions(const Recording& r, int64_t t0, const DataConfig& c, Sample* out) {
  const int64_t dt = tick_ns(c);
  // (dx, dy): the pose difference of consecutive chunk steps rotated into
  // base_link at step 0 (SPEC §1), so the ego path is their running sum.
  const Pose p0 = odom_pose_at(r, t0);
  const Quat to_step0 = conjugate(p0.rotation);
  out->actions.assign(size_t{static_cast<size_t>(c.chunk_length)} * kActionDim, 0.f);
  Pose prev = p0;
  for (int k = 0; k < c.chunk_length; ++k) {
    const int64_t tk = t0 + int64_t{k} * c.chunk_stride * dt;
    const Pose next = odom_pose_at(r, tk + int64_t{c.chunk_stride} * dt);
    const Vec3 d = rotate(to_step0, {next.translation[0] - prev.translation[0],
                                     next.translation[1] - prev.translation[1],
                                     next.translation[2] - prev.translation[2]});
    const CommandValue& cmd = r.command.values[nearest(r.command.stamps, tk)];
    float* a = out->actions.data() + k * kActionDim;
    a[0] = static_cast<float>(cmd.vx);
    a[1] = static_cast<float>(cmd.articulation);
    a[2] = static_cast<float>(d[0]);
    a[3] = static_cast<float>(d[1]);
    a[4] = static_cast<float>(cmd.boom_rate);
    a[5] = static_cast<float>(cmd.bucket_rate);
    prev = next;
  }
}

}  // namespace sensvla::data

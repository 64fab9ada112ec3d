// Loader dynamics: joints with lag and limits, the articulated kinematics of
// machine.h integrated with explicit Euler at the 1 ms physics step, the
// rear/front attitude from the ground, and the bucket's interaction with
// the pile (fill) and the dump target.
#include "sim/machine.h"

#include <algorithm>
#include <cmath>

#include "sim/world.h"

namespace sensvla::sim {
namespace {

// First-order lag towards `target`, then rate and position limits.
double lagged_rate(double rate, double target, double tau, double max_rate, double dt) {
  rate += (std::clamp(target, -max_rate, max_rate) - rate) * std::min(1.0, dt / tau);
  return std::clamp(rate, -max_rate, max_rate);
}

void integrate_joint(double* q, double* rate, double lo, double hi, double dt) {
  *q += *rate * dt;
  if (*q <= lo) *q = lo, *rate = std::max(0.0, *rate);
  if (*q >= hi) *q = hi, *rate = std::min(0.0, *rate);
}

}  // namespace

double rear_axle_radius(const MachineParams& p, double gamma) {
  return (p.lr * std::cos(gamma) + p.lf) / std::sin(gamma);
}

double articulation_for_curvature(const MachineParams& p, double kappa) {
  // Curvature sin(g) / (lr cos(g) + lf) grows monotonically with g on
  // [0, limit]; bisection keeps this valid for unequal lf, lr.
  const double target = std::abs(kappa);
  if (target < 1e-12) return 0.0;
  double lo = 0, hi = p.max_articulation;
  if (target >= 1.0 / rear_axle_radius(p, hi)) return std::copysign(hi, kappa);
  for (int i = 0; i < 50; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::sin(mid) / (p.lr * std::cos(mid) + p.lf) < target ? lo : hi) = mid;
  }
  return std::copysign(0.5 * (lo + hi), kappa);
}

void Machine::step_joints(const Command& cmd, double dt) {
  // Drivetrain: lag towards the commanded speed within the traction limits.
  double target = std::clamp(cmd.vx, -p_.max_reverse, p_.max_speed);
  if (s_.digging && target > 0) target = std::min(target, s_.fill >= p_.capacity ? 0.0 : 1.2);  // pile resists
  double accel = (target - s_.speed) / p_.speed_tau;
  const bool braking = s_.speed * accel < 0;
  accel = std::clamp(accel, braking ? -p_.max_decel : -p_.max_accel, braking ? p_.max_decel : p_.max_accel);
  s_.speed += accel * dt;
  // Steering: a servo on the articulation angle with a pump rate limit.
  const double goal = std::clamp(cmd.articulation, -p_.max_articulation, p_.max_articulation);
  s_.articulation_rate = std::clamp((goal - s_.articulation) / p_.articulation_tau, -p_.max_articulation_rate,
                                    p_.max_articulation_rate);
  integrate_joint(&s_.articulation, &s_.articulation_rate, -p_.max_articulation, p_.max_articulation, dt);
  s_.boom_rate = lagged_rate(s_.boom_rate, cmd.boom_rate, p_.boom_tau, p_.boom_max_rate, dt);
  integrate_joint(&s_.boom, &s_.boom_rate, p_.boom_min, p_.boom_max, dt);
  s_.bucket_rate = lagged_rate(s_.bucket_rate, cmd.bucket_rate, p_.bucket_tau, p_.bucket_max_rate, dt);
  integrate_joint(&s_.bucket, &s_.bucket_rate, p_.bucket_min, p_.bucket_max, dt);
}

void Machine::step(const Command& cmd, double dt, World* world) {
  step_joints(cmd, dt);
  const double g = s_.articulation, u = s_.speed;
  const double w = (u * std::sin(g) - p_.lf * s_.articulation_rate) / (std::cos(g) + p_.lf / p_.lr);
  s_.lateral = w;
  s_.yaw_rate = w / p_.lr;
  const double c = std::cos(s_.yaw), s = std::sin(s_.yaw);
  s_.x += (u * c - w * s) * dt;
  s_.y += (u * s + w * c) * dt;
  s_.yaw = wrap_angle(s_.yaw + s_.yaw_rate * dt);
  travel_since_dig_ += std::abs(u) * dt;
  if (world) update_attitude(*world);
}

void Machine::update_attitude(const World& world) {
  // Each body rests on its axle: pitch from the joint to the axle centre,
  // roll across the track.
  auto attitude = [&](double heading, double axle_offset, double* pitch, double* roll) {
    const double c = std::cos(heading), s = std::sin(heading);
    const double ax = s_.x + axle_offset * c, ay = s_.y + axle_offset * s;
    const double hj = world.surface_height(s_.x, s_.y), ha = world.surface_height(ax, ay);
    const double hl = world.surface_height(ax - 0.5 * p_.track * s, ay + 0.5 * p_.track * c);
    const double hr = world.surface_height(ax + 0.5 * p_.track * s, ay - 0.5 * p_.track * c);
    *pitch = std::atan2(axle_offset > 0 ? hj - ha : ha - hj, std::abs(axle_offset));
    *roll = std::atan2(hl - hr, p_.track);  // left side up = positive roll
  };
  s_.z = world.surface_height(s_.x, s_.y);
  attitude(s_.yaw, -p_.lr, &s_.pitch, &s_.roll);
  attitude(s_.yaw + s_.articulation, p_.lf, &s_.front_pitch, &s_.front_roll);
}

Pose Machine::base_pose() const { return {rot_ypr(s_.yaw, s_.pitch, s_.roll), {s_.x, s_.y, s_.z}}; }

Pose Machine::front_pose() const {
  return {rot_ypr(s_.yaw + s_.articulation, s_.front_pitch, s_.front_roll), {s_.x, s_.y, s_.z}};
}

Vec3 Machine::bucket_lip() const {
  const double psi = bucket_pitch();
  const double fwd = p_.boom_pivot_x + p_.boom_length * std::cos(s_.boom) + p_.bucket_length * std::cos(psi);
  const double up = p_.boom_pivot_z + p_.boom_length * std::sin(s_.boom) + p_.bucket_length * std::sin(psi);
  return front_pose().apply({fwd, 0, up});
}

std::array<std::array<double, 2>, 8> Machine::footprint() const {
  std::array<std::array<double, 2>, 8> out;
  const double hw = 0.5 * p_.body_width;
  auto body = [&](double heading, double x0, double x1, int k) {
    const double c = std::cos(heading), s = std::sin(heading);
    const double xs[4] = {x0, x1, x1, x0}, ys[4] = {-hw, -hw, hw, hw};
    for (int i = 0; i < 4; ++i) out[k + i] = {s_.x + c * xs[i] - s * ys[i], s_.y + s * xs[i] + c * ys[i]};
  };
  body(s_.yaw, -p_.rear_overhang, 0, 0);
  body(s_.yaw + s_.articulation, 0, p_.front_reach, 4);
  return out;
}

void Machine::interact(World& world, double dt) {
  const Vec3 lip = bucket_lip();
  const double heading = s_.yaw + s_.articulation;
  const double depth = world.surface_height(lip.x, lip.y) - lip.z;
  s_.digging = world.pile_material(lip.x, lip.y) > 0.05 && depth > 0 && bucket_pitch() < 0.45;
  if (s_.digging && s_.fill < p_.capacity) {
    // The mouth shaves what it passes through: width x cut depth x travel,
    // curling scoops a mouth's worth more; the cut comes out of the pile.
    const double scoop = std::max(0.0, s_.bucket_rate) * dt * p_.bucket_length;
    const double want = p_.bucket_width * std::min(depth, p_.bucket_mouth) * (travel_since_dig_ + scoop);
    const double c = std::cos(heading), s = std::sin(heading);
    const double removed = world.dig(lip.x + 0.25 * c, lip.y + 0.25 * s, heading, 0.4, 0.5 * p_.bucket_width,
                                     lip.z, std::min(want, p_.capacity - s_.fill));
    s_.fill = std::min(p_.capacity, s_.fill + removed);
  }
  travel_since_dig_ = 0;
  // Dumping: the load pours once the bucket tips below -0.5 rad.
  if (bucket_pitch() < -0.5 && s_.fill > 0) {
    const double out = std::min(s_.fill, 2.0 * dt);
    s_.fill -= out;
    s_.dumped += out;
    for (const Box& b : world.boxes) {
      const double cb = std::cos(b.yaw), sb = std::sin(b.yaw);
      const double lx = cb * (lip.x - b.centre.x) + sb * (lip.y - b.centre.y);
      const double ly = -sb * (lip.x - b.centre.x) + cb * (lip.y - b.centre.y);
      if (b.material == Material::DumpTarget && std::abs(lx) < b.half.x + 0.8 && std::abs(ly) < b.half.y + 0.8 &&
          lip.z > b.centre.z - b.half.z) {  // above the floor of the bed/hopper: it falls in
        s_.dumped_on_target += out;
        break;
      }
    }
  }
}

}  // namespace sensvla::sim

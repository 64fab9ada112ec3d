// Centre-articulated wheel loader: kinematics, drivetrain and hydraulics.
//
// Frames (SPEC §1): base_link is the rear body (cab, engine, sensors) with
// its origin at the articulation joint on the ground; the front body
// (boom, bucket) turns about the joint's vertical axis by the articulation
// angle gamma, positive = front turned left. With u the longitudinal and w
// the lateral speed of the joint in base_link, and no side slip at either
// axle (joint to rear axle l_r, to front axle l_f):
//   yaw_rate = w / l_r,   w = (u sin(gamma) - l_f gamma_dot) / (cos(gamma) + l_f / l_r)
// so at constant gamma the rear axle runs on a circle of radius
// (l_r cos(gamma) + l_f) / sin(gamma) (tests check this against the axle-line
// construction). Speed, articulation and the boom/bucket joints follow
// their commands through first-order lags with rate and position limits.
#pragma once

#include <array>

#include "sim/geometry.h"

namespace sensvla::sim {

struct World;

struct MachineParams {
  double lf = 1.7, lr = 1.7;             // joint to front / rear axle, m
  double track = 2.3;                    // wheel track, m
  double max_articulation = 0.70;        // rad (40 deg), hard stop
  double max_articulation_rate = 0.40;   // rad/s, steering pump limit
  double articulation_tau = 0.15;        // s, steering servo lag
  double max_speed = 5.5, max_reverse = 3.5;  // m/s
  double max_accel = 1.2, max_decel = 2.5;    // m/s^2
  double speed_tau = 0.35;               // s, drivetrain lag
  double boom_min = -0.62, boom_max = 0.85, boom_max_rate = 0.35, boom_tau = 0.2;         // rad, rad/s, s
  double bucket_min = -1.75, bucket_max = 0.75, bucket_max_rate = 0.8, bucket_tau = 0.12;  // rad, rad/s, s
  // Boom pivot on the front body (ahead of the joint, above ground), boom
  // and bucket-floor lengths; bucket pitch psi = boom + bucket joint.
  double boom_pivot_x = 1.2, boom_pivot_z = 1.9, boom_length = 3.0, bucket_length = 1.1;
  double bucket_width = 2.8, bucket_mouth = 1.0, capacity = 3.2;  // m, m, m^3
  double rear_overhang = 3.2;            // joint to the rear counterweight, m
  double front_reach = 2.6;              // joint to the front of the front frame, m
  double body_width = 2.6;
};

struct MachineState {
  double x = 0, y = 0, yaw = 0;           // base_link on the ground, world frame
  double z = 0, pitch = 0, roll = 0;      // rear-body attitude from the ground under it
  double front_pitch = 0, front_roll = 0;
  double speed = 0;                       // base_link longitudinal speed, m/s
  double lateral = 0;                     // base_link lateral speed (joint side-slips on curves), m/s
  double yaw_rate = 0;
  double articulation = 0, articulation_rate = 0;
  double boom = 0, boom_rate = 0, bucket = 0, bucket_rate = 0;
  double fill = 0;                        // m^3 in the bucket
  double dumped = 0, dumped_on_target = 0;  // m^3, totals
  bool digging = false;                   // bucket lip under the pile surface
};

struct Command {
  double vx = 0, articulation = 0, boom_rate = 0, bucket_rate = 0;
};

class Machine {
 public:
  explicit Machine(MachineParams params = {}) : p_(params) {}
  const MachineParams& params() const { return p_; }
  MachineState& state() { return s_; }
  const MachineState& state() const { return s_; }

  // Advances by dt seconds; world supplies ground heights and the pile.
  void step(const Command& cmd, double dt, World* world);
  // Digs and dumps once per control tick (digging needs cell-sized travel).
  void interact(World& world, double dt);

  Pose base_pose() const;   // base_link in the world
  Pose front_pose() const;  // front body frame (origin at the joint, x forward)
  Vec3 bucket_lip() const;  // world position of the bucket lip centre
  double bucket_pitch() const { return s_.boom + s_.bucket; }
  // Outline of each body in the world: rear[4], front[4] (x, y corners).
  std::array<std::array<double, 2>, 8> footprint() const;

 private:
  void step_joints(const Command& cmd, double dt);
  void update_attitude(const World& world);
  MachineParams p_;
  MachineState s_;
  double travel_since_dig_ = 0;
};

// Steady rear-axle turning radius at articulation gamma (kinematic model).
double rear_axle_radius(const MachineParams& p, double gamma);
// Articulation whose steady rear-axle curvature is kappa (1/m), clamped to the limit.
double articulation_for_curvature(const MachineParams& p, double kappa);

}  // namespace sensvla::sim

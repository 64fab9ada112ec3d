// The two operator programs: the loading V-cycle and tunnel driving. All
// thresholds are metric and come from the machine geometry (lip reach,
// dump stand-off) so that speeds and paths depend on the distances the
// lidar sees.
#include <algorithm>
#include <cmath>

#include "sim/operator.h"

namespace sensvla::sim {
namespace {

// Proportional lever towards a joint goal.
double lever(double q, double goal, double gain, double max_rate) { return clamp(gain * (goal - q), -max_rate, max_rate); }

double moved(const MachineState& s, double x, double y) { return std::hypot(s.x - x, s.y - y); }

// Horizontal reach of the bucket lip ahead of the joint with the boom down.
double lip_reach(const MachineParams& p) {
  return p.boom_pivot_x + p.boom_length * std::cos(p.boom_min) + p.bucket_length;
}

}  // namespace

Command Operator::act_loading(const Machine& m, const World& w, double t) {
  const MachineState& s = m.state();
  const MachineParams& p = m.params();
  const LoadingSite& site = scene_->site;
  const double agg = style_.aggressiveness, el = t - phase_start_, psi = m.bucket_pitch();
  Command c;
  switch (phase_) {
    case Phase::Approach: {
      const double gap = face_distance(m, w) - lip_reach(p);  // lip to the pile toe
      c.vx = clamp(0.5 + 0.3 * gap, 0.7, 3.5) * agg;          // slow down with distance
      c.articulation = pursue_line(m, site.approach_x, site.approach_y, site.face_dir_x, site.face_dir_y, 5 + s.speed);
      c.boom_rate = lever(s.boom, p.boom_min, 1.5, 0.3 * agg);
      c.bucket_rate = lever(s.bucket, -0.08 - s.boom, 3.0, 0.6 * agg);
      if (s.digging) enter(Phase::Penetrate, t), mark_x_ = s.x, mark_y_ = s.y;
      break;
    }
    case Phase::Penetrate:
      c.vx = 1.0 * agg;
      c.articulation = pursue_line(m, site.approach_x, site.approach_y, site.face_dir_x, site.face_dir_y, 5);
      c.bucket_rate = lever(s.bucket, -0.08 - s.boom, 3.0, 0.6 * agg);
      if (moved(s, mark_x_, mark_y_) > 1.0 || s.fill > 0.45 * p.capacity || el > 4) enter(Phase::Fill, t);
      break;
    case Phase::Fill:
      c.vx = 0.5;
      c.articulation = 0;
      c.boom_rate = 0.22 * agg;
      c.bucket_rate = psi < 0.55 ? 0.6 * agg : 0.0;
      if ((s.fill >= 0.92 * p.capacity && psi > 0.3) || s.boom > -0.1 || el > 8) {
        enter(Phase::ReverseOut, t), mark_x_ = s.x, mark_y_ = s.y;
      }
      break;
    case Phase::ReverseOut: {
      c.vx = -2.0 * agg;
      c.articulation = -site.dump_side * 0.55;
      c.boom_rate = lever(s.boom, -0.1, 1.5, 0.3 * agg);
      c.bucket_rate = lever(psi, 0.5, 3.0, 0.5);
      const double bearing = std::atan2(site.dump_y - s.y, site.dump_x - s.x);
      const double back = moved(s, mark_x_, mark_y_);
      if ((back > 7 && std::abs(wrap_angle(bearing - s.yaw)) < 0.25) || back > 13) enter(Phase::ToDump, t);
      break;
    }
    case Phase::ToDump: {
      // Distances measured like the lidar would, along the front frame's
      // heading to the dump target's face: the lip, at its dumping pose, must
      // reach 0.8 m past the face, and no front corner may come closer than 0.25 m.
      const Box& box = w.boxes[site.dump_box];
      const double h = s.yaw + s.articulation, ch = std::cos(h), sh = std::sin(h);
      double clear = 100;
      for (double lateral : {-0.5 * p.body_width, 0.0, 0.5 * p.body_width}) {
        const Vec3 o{s.x + p.front_reach * ch - lateral * sh, s.y + p.front_reach * sh + lateral * ch, box.centre.z};
        Hit hit;
        if (ray_box(box, o, {ch, sh, 0}, 0, 100, &hit)) clear = std::min(clear, hit.t);
      }
      const double reach = p.boom_pivot_x + p.boom_length * std::cos(p.boom_max) + p.bucket_length * std::cos(0.9);
      const Vec3 back{s.x + (reach - 10) * ch, s.y + (reach - 10) * sh, box.centre.z};
      Hit face;
      const double lip_short = ray_box(box, back, {ch, sh, 0}, 0, 100, &face) ? face.t - 10 + 0.8 : 100;
      const double gap = std::min(clear - 0.25, lip_short);
      c.vx = gap < 0.05 ? 0.0 : clamp(0.4 * gap, 0.15, 3.0 * agg);
      c.articulation = pursue_point(m, site.dump_x, site.dump_y);
      c.boom_rate = lever(s.boom, p.boom_max - 0.02, 1.5, 0.3 * agg);
      c.bucket_rate = lever(psi, 0.45, 3.0, 0.5);
      if (gap < 0.3 && s.boom > p.boom_max - 0.08 && std::abs(s.speed) < 0.15) enter(Phase::Dump, t);
      break;
    }
    case Phase::Dump:
      c.bucket_rate = psi > -0.9 ? -0.8 * agg : 0.0;
      if (s.fill <= 1e-3 && el > 1.0) {
        ++cycles_;
        enter(Phase::BackOff, t), mark_x_ = s.x, mark_y_ = s.y;
      }
      break;
    case Phase::BackOff:
      c.vx = -1.6 * agg;
      // Straight back first: articulating at the target would swing the front frame into it.
      c.articulation = moved(s, mark_x_, mark_y_) < 1.5 ? s.articulation : site.dump_side * 0.45;
      c.boom_rate = s.boom > p.boom_max - 0.3 && moved(s, mark_x_, mark_y_) < 1.5 ? 0.0 : lever(s.boom, p.boom_min, 1.5, 0.3 * agg);
      c.bucket_rate = lever(psi, 0.2, 3.0, 0.6);
      if (moved(s, mark_x_, mark_y_) > 6 || el > 10) enter(Phase::Approach, t);
      break;
    default:
      break;
  }
  return c;
}

Command Operator::act_driving(const Machine& m, const World& w, double t) {
  const MachineState& s = m.state();
  const Tunnel& tunnel = w.tunnel;
  const double agg = style_.aggressiveness, el = t - phase_start_;
  segment_ = std::max(0, tunnel.locate(s.x, s.y, segment_));
  double s_now, u_now;
  tunnel.to_centreline(s.x, s.y, segment_, &s_now, &u_now);
  s_progress_ = std::max(s_progress_, s_now);
  Command c;
  c.boom_rate = lever(s.boom, -0.25, 1.5, 0.2);  // carry position, bucket curled: clear of the floor
  c.bucket_rate = lever(m.bucket_pitch(), 0.4, 3.0, 0.4);
  // Pure pursuit on the centreline.
  const double ld = 5.0 + 1.0 * std::abs(s.speed);
  double lx, ly, tx, ty, tx2, ty2;
  tunnel.at_arclength(s_now + ld, &lx, &ly, &tx, &ty);
  // Steering a standing articulated machine swings its rear body, which
  // moves the pursuit point again: below walking speed the operator holds it.
  c.articulation = std::abs(s.speed) < 0.3 ? s.articulation : pursue_point(m, lx, ly);
  // Speed: lateral acceleration on the sharpest bend ahead, wall clearance, the exit.
  double kappa = 0;
  for (double a = 0; a < 20; a += 5) {
    tunnel.at_arclength(s_now + a, &lx, &ly, &tx, &ty);
    tunnel.at_arclength(s_now + a + 5, &lx, &ly, &tx2, &ty2);
    kappa = std::max(kappa, std::abs(std::atan2(tx * ty2 - ty * tx2, tx * tx2 + ty * ty2)) / 5);
  }
  double clearance = 10;
  for (const auto& corner : m.footprint()) {
    const int seg = tunnel.locate(corner[0], corner[1], segment_);
    if (seg < 0) continue;
    double cs, cu;
    tunnel.to_centreline(corner[0], corner[1], seg, &cs, &cu);
    clearance = std::min(clearance, tunnel.segments()[seg].half_width - std::abs(cu));
  }
  const double remaining = tunnel.length() - 10 - s_now;
  double v = std::min({4.5 * agg, std::sqrt(0.9 / std::max(kappa, 1e-3)), std::max(0.6, 2.0 * (clearance - 0.3)),
                       std::max(0.0, 0.5 * remaining)});
  switch (phase_) {
    case Phase::Drive:
      if (!stops_.empty()) v = std::min(v, std::max(0.0, 0.7 * (stops_.front() - s_now)) + 0.2);
      if (!reversals_.empty()) v = std::min(v, std::max(0.0, 0.7 * (reversals_.front() - s_now)) + 0.2);
      c.vx = v;
      if (!stops_.empty() && s_now >= stops_.front()) {
        stops_.erase(stops_.begin());
        resume_at_ = t + rng_.uniform(2, 4);
        enter(Phase::Stop, t);
      } else if (!reversals_.empty() && s_now >= reversals_.front()) {
        reversals_.erase(reversals_.begin());
        enter(Phase::Reverse, t), mark_x_ = s.x, mark_y_ = s.y;
      } else if (remaining < 0.3) {
        enter(Phase::Arrived, t);
      }
      break;
    case Phase::Stop:
      c.vx = 0;
      c.articulation = s.articulation;
      if (t >= resume_at_) enter(Phase::Drive, t);
      break;
    case Phase::Reverse:
      c.vx = -1.0 * agg;
      c.articulation = 0;
      if (moved(s, mark_x_, mark_y_) > 4 || el > 8) enter(Phase::Drive, t);
      break;
    default:
      c.vx = 0;
      c.articulation = s.articulation;
      break;
  }
  return c;
}

}  // namespace sensvla::sim

// Expert operators: the demonstrations whose 25 Hz commands are the action
// ground truth. Each sees the world exactly (metric distances to the pile
// face, walls and dump target) and acts through the same Command a human
// gives the machine.
//  - Loading: a V-cycle state machine: approach the pile face slowing with
//    distance while lowering the bucket, penetrate, lift and curl to fill,
//    reverse out articulated, travel to the dump target raising the boom,
//    dump, back off, and again.
//  - Driving: pure pursuit on the tunnel centreline, speed limited by the
//    curvature ahead and the wall clearance, with planned stops and short
//    reversals, halting at the exit portal.
// A per-sequence style (aggressiveness, smoothness) scales speeds and
// filters commands, and Ornstein-Uhlenbeck noise perturbs them, so no two
// demonstrations are alike.
#pragma once

#include <string>
#include <vector>

#include "sim/machine.h"
#include "sim/rng.h"
#include "sim/scene.h"

namespace sensvla::sim {

struct OperatorStyle {
  double aggressiveness = 1.0;  // scales speeds and hydraulic rates, 0.75..1.25
  double smoothness = 0.25;     // s, low-pass time constant on vx and articulation
  double noise = 1.0;           // scales the command noise
  static OperatorStyle draw(Rng& rng);
};

enum class Phase {
  Approach, Penetrate, Fill, ReverseOut, ToDump, Dump, BackOff,  // loading
  Drive, Stop, Reverse, Arrived                                  // driving
};
const char* phase_name(Phase p);

class Operator {
 public:
  Operator(const Scene& scene, OperatorStyle style, Rng rng);
  // Called every control tick (dt = 40 ms) with the current machine state.
  Command act(const Machine& machine, const World& world, double t, double dt);
  Phase phase() const { return phase_; }
  int cycles() const { return cycles_; }            // completed loading cycles (dumped)
  double progress() const { return s_progress_; }   // tunnel arc length reached
  bool finished() const { return phase_ == Phase::Arrived; }
  // The task prompt for the current phase (paraphrase fixed per sequence).
  std::string prompt() const;

 private:
  Command act_loading(const Machine& m, const World& w, double t);
  Command act_driving(const Machine& m, const World& w, double t);
  // Pure pursuit towards a lookahead point on the line p + s*dir.
  double pursue_line(const Machine& m, double px, double py, double dx, double dy, double lookahead) const;
  double pursue_point(const Machine& m, double x, double y) const;
  double face_distance(const Machine& m, const World& w) const;
  void enter(Phase p, double t);
  Command finish(Command raw, double dt);

  const Scene* scene_;
  OperatorStyle style_;
  Rng rng_;
  Phase phase_;
  double phase_start_ = 0;
  double mark_x_ = 0, mark_y_ = 0;  // where the current phase began
  int cycles_ = 0;
  int segment_ = 0;
  double s_progress_ = 0;
  std::vector<double> stops_, reversals_;  // tunnel arc lengths
  double resume_at_ = 0;
  int prompt_variant_ = 0;
  Command filtered_;
  double noise_v_ = 0, noise_g_ = 0;
};

}  // namespace sensvla::sim

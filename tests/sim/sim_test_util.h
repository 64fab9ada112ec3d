// Shared helpers of the simulator tests: analytic scenes and a closed-loop
// operator run without sensors.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "sim/machine.h"
#include "sim/operator.h"
#include "sim/scene.h"

namespace sensvla::sim::testing {

// Flat ground at z = 0 (a plane) over [-100, 100]^2.
inline World flat_world() {
  World w;
  w.underground = false;
  w.terrain = Heightfield(-100, -100, 1.0, 201, 201, 0.f);
  return w;
}

struct OperatorRun {
  bool collision = false;
  double collision_time = -1;
  int cycles = 0;
  double dumped_on_target = 0;
  double progress = 0;
  bool finished = false;
  double seconds = 0;
};

// Runs operator + machine at 1 ms for up to max_s (stopping at `until`).
template <class Until>
OperatorRun run_operator(Scene& scene, uint64_t seed, double max_s, Until until) {
  Machine machine;
  MachineState& s = machine.state();
  s.x = scene.start_x, s.y = scene.start_y, s.yaw = scene.start_yaw, s.boom = -0.3, s.bucket = 0.3;
  Rng style_rng(seed, 0, "style");
  Operator op(scene, OperatorStyle::draw(style_rng), Rng(seed, 0, "operator"));
  Command cmd;
  OperatorRun r;
  const long steps = static_cast<long>(max_s * 1000);
  for (long ms = 0; ms < steps; ++ms) {
    if (ms % 40 == 0) {
      cmd = op.act(machine, scene.world, ms * 1e-3, 0.04);
      machine.interact(scene.world, 0.04);
      for (const auto& c : machine.footprint()) {
        bool hit;
        if (scene.world.underground) {
          hit = !scene.world.tunnel.inside(c[0], c[1], 0);
        } else {
          double g, top;
          Material m;
          scene.world.classify(c[0], c[1], -1, &g, &top, &m);
          hit = m == Material::DumpTarget || m == Material::Rock || m == Material::Wall;
        }
        if (hit && !r.collision) r.collision = true, r.collision_time = ms * 1e-3;
      }
      if (std::getenv("SIM_TRACE") && ms == 0 && !scene.world.boxes.empty()) {
        const Box& b = scene.world.boxes[scene.site.dump_box];
        std::fprintf(stderr, "dump %s at %.2f %.2f %.2f yaw %.2f half %.2f %.2f %.2f\n", scene.world.dump_name.c_str(), b.centre.x, b.centre.y, b.centre.z, b.yaw, b.half.x, b.half.y, b.half.z);
      }
      if (std::getenv("SIM_TRACE") && ms % 500 == 0) {
        const auto& st = machine.state();
        std::fprintf(stderr, "t=%6.2f %-11s x=%6.2f y=%6.2f yaw=%5.2f v=%5.2f g=%5.2f boom=%5.2f bkt=%5.2f psi=%5.2f fill=%4.2f dig=%d cmd v=%5.2f g=%5.2f\n",
                     ms * 1e-3, phase_name(op.phase()), st.x, st.y, st.yaw, st.speed, st.articulation, st.boom, st.bucket,
                     machine.bucket_pitch(), st.fill, st.digging, cmd.vx, cmd.articulation);
        const Vec3 lip = machine.bucket_lip();
        std::fprintf(stderr, "   lip %.2f %.2f %.2f dumped %.2f on target %.2f\n", lip.x, lip.y, lip.z, st.dumped, st.dumped_on_target);
      }
      if (until(op, machine)) {
        r.seconds = ms * 1e-3;
        break;
      }
    }
    machine.step(cmd, 0.001, &scene.world);
    r.seconds = ms * 1e-3;
  }
  r.cycles = op.cycles();
  r.dumped_on_target = machine.state().dumped_on_target;
  r.progress = op.progress();
  r.finished = op.finished();
  return r;
}

}  // namespace sensvla::sim::testing

// Expert operator state machines (see operator.h).
#include "sim/operator.h"

#include <algorithm>
#include <cmath>

namespace sensvla::sim {
namespace {

// Task prompts per phase group, three paraphrases each; "@" stands for the
// dump's name. Immutable: operators on several threads read it at once.
constexpr const char* kPrompts[7][3] = {
    {"Load material from the pile and dump it into the @", "Fill the bucket at the pile face and empty it into the @",
     "Take a bucket of material from the pile and load the @"},
    {"Dump the load into the @", "Drive to the @ and empty the bucket", "Carry the material to the @ and dump it"},
    {"Go back to the pile for the next bucket", "Return to the pile face", "Back away and head to the pile again"},
    {"Drive through the tunnel to the exit", "Follow the tunnel to the portal", "Drive out of the tunnel"},
    {"Stop and wait", "Hold position for a moment", "Stop the machine"},
    {"Back up a few metres", "Reverse a short distance", "Move back slowly"},
    {"Stay at the tunnel exit", "Wait at the portal", "Park at the exit"},
};

std::string prompt_text(int group, int variant, const std::string& dump) {
  std::string out;
  for (const char* c = kPrompts[group][variant]; *c; ++c) {
    if (*c == '@') out += dump;
    else out += *c;
  }
  return out;
}

int prompt_group(Phase p) {
  switch (p) {
    case Phase::Approach: case Phase::Penetrate: case Phase::Fill: return 0;
    case Phase::ReverseOut: case Phase::ToDump: case Phase::Dump: return 1;
    case Phase::BackOff: return 2;
    case Phase::Drive: return 3;
    case Phase::Stop: return 4;
    case Phase::Reverse: return 5;
    case Phase::Arrived: return 6;
  }
  return 0;
}

}  // namespace

const char* phase_name(Phase p) {
  static const char* names[] = {"approach", "penetrate", "fill", "reverse_out", "to_dump", "dump",
                                "back_off", "drive", "stop", "reverse", "arrived"};
  return names[static_cast<int>(p)];
}

OperatorStyle OperatorStyle::draw(Rng& rng) {
  OperatorStyle s;
  s.aggressiveness = rng.uniform(0.75, 1.25);
  s.smoothness = rng.uniform(0.1, 0.45);
  s.noise = rng.uniform(0.5, 1.5);
  return s;
}

Operator::Operator(const Scene& scene, OperatorStyle style, Rng rng)
    : scene_(&scene), style_(style), rng_(rng) {
  phase_ = scene.scenario == Scenario::Loading ? Phase::Approach : Phase::Drive;
  prompt_variant_ = rng_.integer(0, 2);
  if (scene.scenario == Scenario::Driving) {
    const double len = scene.world.tunnel.length();
    for (double s = rng_.uniform(40, 90); s < len - 30; s += rng_.uniform(60, 140)) {
      (rng_.chance(0.35) ? reversals_ : stops_).push_back(s);
    }
  }
}

std::string Operator::prompt() const {
  return prompt_text(prompt_group(phase_), prompt_variant_, scene_->world.dump_name);
}

void Operator::enter(Phase p, double t) {
  phase_ = p;
  phase_start_ = t;
}

double Operator::pursue_point(const Machine& m, double x, double y) const {
  const auto& s = m.state();
  const double dx = x - s.x, dy = y - s.y;
  const double alpha = wrap_angle(std::atan2(dy, dx) - s.yaw);
  const double ld = std::max(1.0, std::hypot(dx, dy));
  return articulation_for_curvature(m.params(), 2 * std::sin(alpha) / ld);
}

double Operator::pursue_line(const Machine& m, double px, double py, double dx, double dy, double lookahead) const {
  const auto& s = m.state();
  const double along = (s.x - px) * dx + (s.y - py) * dy;
  return pursue_point(m, px + (along + lookahead) * dx, py + (along + lookahead) * dy);
}

// Distance from the joint to the pile toe straight ahead of the front body.
double Operator::face_distance(const Machine& m, const World& w) const {
  const auto& s = m.state();
  const double h = s.yaw + s.articulation, c = std::cos(h), sn = std::sin(h);
  for (double d = 0; d < 40; d += 0.25) {
    if (w.pile_material(s.x + d * c, s.y + d * sn) > 0.3) return d;
  }
  return 40;
}

Command Operator::act(const Machine& machine, const World& world, double t, double dt) {
  Command raw = scene_->scenario == Scenario::Loading ? act_loading(machine, world, t) : act_driving(machine, world, t);
  return finish(raw, dt);
}

// Style: a first-order filter on vx and articulation (hydraulic rates are
// already smooth levers) and Ornstein-Uhlenbeck noise with a 1 s time constant.
Command Operator::finish(Command raw, double dt) {
  const double a = std::min(1.0, dt / style_.smoothness), k = std::exp(-dt / 1.0);
  noise_v_ = k * noise_v_ + std::sqrt(1 - k * k) * 0.08 * style_.noise * rng_.normal();
  noise_g_ = k * noise_g_ + std::sqrt(1 - k * k) * 0.02 * style_.noise * rng_.normal();
  filtered_.vx += a * (raw.vx - filtered_.vx);
  filtered_.articulation += a * (raw.articulation - filtered_.articulation);
  Command out = filtered_;
  if (std::abs(raw.vx) > 0.05) out.vx += noise_v_;  // a stopped operator holds the pedal still
  out.articulation += noise_g_;
  out.boom_rate = raw.boom_rate, out.bucket_rate = raw.bucket_rate;
  return out;
}

}  // namespace sensvla::sim

// The machine's rate and range limits, applied last to every command, and
// the controlled stop of SPEC §10 (vx → 0 at ≤ 1.5 m/s², articulation held,
// boom and bucket rates 0).
//
// The limits are the machine's, handed in as a config: the defaults are
// those of the simulated loader (sim/machine.h MachineParams; a test keeps
// them equal), a live machine passes its own. Order per tick, from the
// previous command `prev` over dt seconds:
//   vx            clamp to [−max_reverse, max_speed], then slew: |vx| may grow
//                 by max_accel·dt and shrink by max_decel·dt (through zero:
//                 braking to 0 first, accelerating after, within one dt)
//   articulation  clamp to ±max_articulation, then slew ±max_articulation_rate·dt
//   boom, bucket  clamp the rates to ±max_boom_rate, ±max_bucket_rate
// A non-finite vx or articulation request keeps the previous value, a
// non-finite rate becomes 0 (the chunk check refuses such chunks first;
// this is the last line). Units: m/s, m/s², rad,
// rad/s, s. Pure functions, no allocation. Torch-free.
#pragma once

namespace sensvla::runtime {

struct MachineLimits {
  double max_speed = 5.5, max_reverse = 3.5;  // m/s forward / reverse
  double max_accel = 1.2, max_decel = 2.5;    // m/s²
  double max_articulation = 0.70;             // rad (40°)
  double max_articulation_rate = 0.40;        // rad/s
  double max_boom_rate = 0.35;                // rad/s
  double max_bucket_rate = 0.8;               // rad/s
  double stop_decel = 1.5;                    // m/s², the controlled stop (SPEC §10)
};

// The four commanded values of a LoaderCommand (SPEC §2).
struct CommandValues {
  double vx = 0, articulation = 0, boom_rate = 0, bucket_rate = 0;
};

// Speed from `prev` toward `want` in dt: |v| grows at most accel·dt, shrinks
// at most decel·dt.
double slew_speed(double prev, double want, double accel, double decel, double dt) noexcept;

// `want` within the limits, reached from `prev` in dt.
CommandValues limit_command(const CommandValues& want, const CommandValues& prev, double dt,
                            const MachineLimits& limits) noexcept;

// One tick of the controlled stop from `prev`: vx toward 0 at stop_decel,
// articulation held at prev's (clamped to range), rates 0.
CommandValues stop_command(const CommandValues& prev, double dt, const MachineLimits& limits) noexcept;

}  // namespace sensvla::runtime

// `sensvla bridge --simulate`: the steppable simulator (sim::Session) on the
// ROS 2 wire in real time, moved by the `/vehicle/command` it receives, so
// `serve` + `bridge --simulate` is the closed loop of SPEC §10 across two
// processes (docs/dds.md "bridge --simulate").
//
// Per 40 ms tick (simulated time paced by the steady clock, 1 s simulated =
// 1 s wall):
//   1. the command: the newest `/vehicle/command` received, if it is at most
//      `command_timeout_s` (200 ms) old by its reception time; otherwise
//      (none yet, the node gone or stalled) the machine holds still: vx 0,
//      boom and bucket rates 0, articulation where it is;
//   2. Session::step(command): 40 ms of physics;
//   3. the messages the sensors emitted on the way pass the fault injector
//      (loop::FaultInjector, the --faults spec as in `drive`) and are
//      written each at its arrival (log) time, header stamps moved onto ROS
//      time (stamp + wall_start − session start; latched /tf_static and
//      /task/prompt carry none); the scripted operator's command goes to
//      `/ground_truth/expert_command` (for `serve --policy expert`), the
//      physics events to `/ground_truth/events`.
// The simulator's own /vehicle/command and BEV labels are not published
// (the node publishes commands; labels are training data).
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "closed_loop/fault_injector.h"
#include "dds/participant.h"

namespace sensvla::loop {

struct SimBridgeOptions {
  std::string scenario = "loading";  // loading | driving
  std::string preset = "demo";
  uint64_t seed = 0;
  double duration_s = 60;            // simulated = wall seconds
  std::string faults;                // SPEC §10 --faults
  double command_timeout_s = 0.2;    // an older command is not followed
  double wait_for_node_s = 0;        // > 0: wait up to this long for a /vehicle/command writer first
  dds::ParticipantOptions participant;
  const std::atomic<bool>* stop = nullptr;
};

struct SimBridgeReport {
  std::string scenario;
  uint64_t seed = 0;
  int domain = 0;
  double sim_s = 0, wall_s = 0;
  bool stopped = false;                  // ended by the stop flag
  bool node_found = true;                // wait_for_node_s: a command writer matched
  int cycles = 0, dumps = 0, collisions = 0;
  double dumped_m3 = 0, tunnel_progress_m = 0;
  bool tunnel_exit = false;
  int64_t commands_received = 0, ticks = 0, ticks_followed = 0, ticks_held = 0;
  int64_t messages = 0, bytes = 0, write_failures = 0;
  double lateness_p50_ms = -1, lateness_p99_ms = -1;  // write time behind the message's arrival time
  FaultCounters faults;
  std::vector<std::string> events;  // the events' JSON, in order
};

// Runs the bridge until the session's duration, *stop, or forever never.
// BadInput for bad options.
SimBridgeReport run_sim_bridge(const SimBridgeOptions& options);

std::string to_json(const SimBridgeReport& report);

}  // namespace sensvla::loop

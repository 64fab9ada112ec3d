// One closed-loop episode of `sensvla drive` (SPEC §10): the simulator moved
// by the runtime's commands, the runtime fed by the simulated sensors through
// the fault injector, the chunk source computing in simulated time.
//
// Per 40 ms tick t (simulated time; everything is deterministic for a seed
// with fixed latency):
//   1. the sensor messages that arrived by t (sim::Session::take_messages)
//      pass the fault injector; what comes out is written to the episode's
//      MCAP, appended to the live recording (the observation's source) and
//      summarised for the watchdog;
//   2. a chunk whose inference is done by t is handed to the controller
//      (arrival = its ready time) and its path goes to /policy/path;
//   3. Controller::tick(t): the command, the mode, /runtime/status;
//   4. no inference in flight: the controller's request for t is computed
//      at once on the messages received by t; it is ready at t + latency
//      (fixed:MS, or the wall time the computation took: measured);
//   5. the session steps 40 ms with the command.
// Beside it, the scripted operator drives the same seed alone (no runtime)
// as the reference for cycle time and route.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "closed_loop/fault_injector.h"
#include "closed_loop/metrics.h"
#include "runtime/executor.h"
#include "runtime/watchdog.h"
#include "sim/session.h"
#include "sim/simulator.h"

namespace sensvla::loop {

class ChunkSource;

struct LatencyModel {
  bool measured = false;
  double fixed_ms = 120;
  // "fixed:MS" (0 < MS <= 10000) or "measured"; BadInput naming `where`.
  static LatencyModel parse(const std::string& spec, const std::string& where = "--latency");
  std::string name() const;  // "fixed:120" | "measured"
};

struct DriveOptions {
  std::string policy = "expert";  // checkpoint directory | expert | zero
  std::string scenario = "loading";
  std::string preset = "demo";
  int episodes = 1;
  uint64_t seed = 0;               // episode e simulates seed + e
  double duration_s = 60;
  std::string faults;              // SPEC §10 --faults
  runtime::ExecutorKind executor = runtime::ExecutorKind::Receding;
  int receding_steps = 1;
  LatencyModel latency;
  std::string device = "cpu";
  std::string out_dir;             // episode MCAPs go here ("" = none)
  bool record = true;              // write the episode MCAPs into out_dir
  bool continue_without_camera = false;
};

struct TickTrace {
  double t = 0;                         // s since the episode start
  double x = 0, y = 0, yaw = 0;         // machine base_link, world frame
  double vx = 0;                        // measured speed, m/s
  double cmd_vx = 0, cmd_articulation = 0, cmd_boom = 0, cmd_bucket = 0;
  runtime::Mode mode = runtime::Mode::Stopped;
};

struct EpisodeResult {
  uint64_t seed = 0;
  std::string scenario;
  bool success = false;
  double duration_s = 0;
  int cycles = 0;
  double dumped_m3 = 0;
  double mean_cycle_s = -1, expert_mean_cycle_s = -1;  // -1: no cycle
  int expert_cycles = 0;
  double tunnel_progress_m = 0, tunnel_length_m = 0, expert_tunnel_progress_m = 0;
  bool tunnel_exit = false;
  int collisions = 0;
  double min_clearance_m = 0;
  double path_deviation_m = 0;
  double max_chunk_jump = 0, min_boundary_cosine = 1, max_chunk_accel = 0, jerk_rms = 0;
  std::array<double, 5> mode_s{};      // by runtime::Mode
  int safety_stops = 0;
  int64_t deadline_misses = 0, chunks = 0, compute_failures = 0;
  double inference_p50_ms = -1, inference_p99_ms = -1;  // arrival − observation, simulated time
  double compute_p50_ms = -1, compute_p99_ms = -1;      // wall time of the chunk computations
  std::string mcap;
  double wall_s = 0;
  // CPU seconds of the episode's thread by stage: the runtime's own work per
  // tick (message delivery to the live recording and the watchdog — camera
  // frames decoded for the black check —, taking the chunk, the tick, the
  // episode's logging), the chunk computations, the simulator; and the
  // runtime's per-tick cost quantiles (µs).
  struct Cpu {
    double runtime_s = 0, inference_s = 0, simulator_s = 0;
    double tick_p50_us = -1, tick_p99_us = -1;
  } cpu;
  FaultCounters faults;
  // For the report's pictures.
  std::vector<TickTrace> ticks;
  std::vector<Point2> expert_path;
  std::vector<EventMark> events;
  std::vector<std::pair<double, runtime::Mode>> transitions;  // (t, new mode)
};

// "episode_007": the stem of an episode's files.
std::string episode_stem(int episode);

// The simulation of episode `episode` (seed + episode, the --faults spec
// alone, a driving scene sized so that its tunnel is finishable); shared
// with `bridge --simulate`.
sim::SimOptions sim_options(const DriveOptions& options, int episode);
// A ground-truth event as the metrics read it.
EventMark mark_of(const sim::SimEvent& event);

// Runs episode `episode` (seed = options.seed + episode) with `source`
// (nullptr: the options' expert or zero source is made for the episode).
// `progress` receives simulated seconds as they pass.
EpisodeResult run_episode(const DriveOptions& options, int episode, ChunkSource* source,
                          const std::function<void(double)>& progress = {});

}  // namespace sensvla::loop

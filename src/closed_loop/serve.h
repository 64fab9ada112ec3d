// `sensvla serve`: the §10 runtime as a live ROS 2 node on the DDS wire
// (SPEC §10, §11; docs/dds.md "sensvla serve"). The same pieces as `sensvla
// drive` (MessageSummarizer, ChunkSource, Controller), fed from the wire and
// run on wall-clock (ROS) time instead of simulated time.
//
//   Fast DDS receive threads ── Reader callbacks ──► inbox (mutex, swapped out per tick)
//   control thread, 25 Hz on SystemClock:
//     inbox ─► LiveRecording.add (under live_mutex) ─► MessageSummarizer ─► Controller.on_message
//     Controller.tick(now) ─► /vehicle/command every tick, /runtime/status when it says so
//     Controller.fill_request(now) ─► request slot (try_lock: a tick never waits for it)
//   inference thread:
//     request ─► ChunkSource.prepare (under live_mutex, ~1-2 ms) ─► ChunkSource.act (no lock)
//             ─► Controller.on_chunk (wait-free) ─► /policy/path
//
// Policies: a checkpoint directory (the deployment case); `zero` (stand
// still: the node's own plumbing); `expert`, the simulator's scripted
// operator, read from `/ground_truth/expert_command` (LoaderCommand), which
// only `bridge --simulate` publishes: it drives the same runtime path as a
// model (watchdog, executor, limits) across two processes, and means
// nothing without the simulator.
//
// Starts in `stopped` until every watched stream has spoken (the watchdog);
// a bad sample is counted and dropped by its reader's payload check, one
// that decodes but is implausible by the summariser's verdict (the watchdog
// then holds the stream invalid); the node never dies of one. On stop
// (flag, duration) it publishes a final stop command and waits (<= 1 s) for
// it to be acknowledged. Units: ns, SPEC §1 units.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "dds/participant.h"
#include "runtime/executor.h"
#include "runtime/watchdog.h"

namespace sensvla::loop {

// The topic on which `bridge --simulate` publishes the scripted operator's
// command (sensvla_msgs/msg/LoaderCommand, sensor QoS), for `serve --policy expert`.
inline constexpr const char* kExpertCommandTopic = "/ground_truth/expert_command";

struct ServeOptions {
  std::string policy;  // checkpoint directory | expert | zero
  dds::ParticipantOptions participant;
  runtime::ExecutorKind executor = runtime::ExecutorKind::Receding;
  int receding_steps = 1;
  std::string device = "cpu";
  bool continue_without_camera = false;
  double duration_s = 0;                  // 0: until *stop
  const std::atomic<bool>* stop = nullptr;
  // Each mode change and the first tick: one JSON object (mode, level,
  // reason, t = ROS time in s, deadline_misses, chunks).
  std::function<void(const std::string& json_line)> on_status;
};

struct ServeReport {
  std::string policy;
  int domain = 0;
  double wall_s = 0;
  int64_t ticks = 0, commands_published = 0, statuses_published = 0, paths_published = 0;
  int64_t late_ticks = 0;  // started more than one tick (40 ms) after their schedule; skipped ticks count once
  int64_t deadline_misses = 0, chunks = 0, compute_failures = 0;
  int64_t messages = 0, malformed = 0, undecodable = 0;  // accepted samples; reader check failures; summariser failures
  double jitter_p50_ms = -1, jitter_p99_ms = -1, jitter_max_ms = -1;   // tick start − schedule
  double compute_p50_ms = -1, compute_p99_ms = -1;                      // prepare + act, wall
  double prepare_p50_ms = -1, prepare_p99_ms = -1;                      // the locked part
  // Newest sensor message's writer timestamp → the first command computed
  // from a chunk that saw it (published), ms.
  double sensor_to_command_p50_ms = -1, sensor_to_command_p99_ms = -1;
  std::vector<std::pair<double, std::string>> transitions;  // (ROS time s, mode)
  std::map<std::string, dds::ReaderStats> readers;
};

// Runs the node until *stop or duration_s. BadInput for bad options or an
// unusable checkpoint.
ServeReport serve(const ServeOptions& options);

std::string to_json(const ServeReport& report);

}  // namespace sensvla::loop

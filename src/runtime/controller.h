// The runtime's controller: one 40 ms tick of SPEC §10, from message
// summaries and chunks to one LoaderCommand, the mode and /runtime/status.
//
//   control thread ─ on_message(summary) ─┐
//                                          ├─ tick(now) ─► LoaderCommand, mode, status
//   inference thread ─ on_chunk(chunk) ──► LatestSlot ┘        │
//        ▲                                                     ▼
//        └──────── InferenceRequest ◄── fill_request(now) ─────┘
//
// tick(now), in order:
//   1. take the newest published chunk (handoff.h); stamp its arrival if the
//      producer did not; offer it to the executor (newest observation
//      wins); feed its latency (arrival − observation) to the estimator;
//   2. count a deadline miss when no chunk has come for inference_deadline
//      (once per gap between chunks);
//   3. Watchdog::update: stream health, held causes, the mode;
//   4. the command: stopping/stopped → the controlled stop (the executor is
//      reset, so the next plan is a cold start); otherwise the executor's
//      action at `now`; no plan yet → hold still;
//   5. rate and range limits from the previous command (limits.h).
// Before the first executed command, the "previous command" follows the
// measured vx (odometry) and articulation (joints), so a handover neither
// jumps the steering nor brakes harder than the stop ramp.
//
// Threading contract:
//  - on_message, tick, fill_request, status: the control thread (the DDS
//    node's or `sensvla drive`'s loop serialises message delivery and ticks
//    on it); not thread-safe among themselves.
//  - on_chunk: one inference thread. It copies the chunk into a triple
//    buffer and returns; no lock is shared with the control thread, so
//    inference can never hold up a tick, and a tick never waits.
//  - tick and on_message allocate nothing after construction (a test counts
//    allocations), never block, and are noexcept.
//
// Extension point — observation building (next session): fill_request()
// says which tick the next observation is for (obs_stamp_ns = the tick),
// which inputs the mode masks, and rtc's guided prefix. The observation
// itself must be built by the dataset pipeline's own code (data/sync.h
// rules, data/assembler.h ego-motion compensation and history, the
// policy/observation.h conversion (sensvla_policy_data)), over the latest messages per stream, so
// that the runtime cannot drift from training; nothing here reimplements
// those rules. The chunk it yields goes back through on_chunk() with
// obs_stamp_ns = request.obs_stamp_ns.
//
// Units: ns, SPEC §1 physical units. Torch-free.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "io/ros_messages.h"
#include "runtime/executor.h"
#include "runtime/handoff.h"
#include "runtime/latency.h"
#include "runtime/limits.h"
#include "runtime/watchdog.h"

namespace sensvla::runtime {

struct ControllerConfig {
  ExecutorConfig executor;  // its tick_ns is the control tick
  WatchdogConfig watchdog;
  MachineLimits limits;
  int latency_window = 20;                    // chunks (latency.h)
  double latency_quantile = 0.9;
  int64_t inference_deadline_ns = 200'000'000;  // one chunk step: receding K = 1 wants a chunk this often
  int64_t status_period_ns = 1'000'000'000;     // /runtime/status at 1 Hz besides transitions
  // rtc: rows of the plan's continuation past the frozen prefix handed to the
  // guided solve as its soft steps' targets (policy.h Guidance::soft_steps).
  int rtc_soft_steps = 2;
};

// The /runtime/status values (SPEC §10) and the counters behind them.
struct RuntimeStatus {
  Mode mode = Mode::Stopped;
  int level = 2;
  const char* reason = "";        // the watchdog's text; valid until the next tick
  double inference_ms = -1;       // latency of the newest chunk (arrival − observation); -1 before one
  double latency_estimate_ms = 0; // windowed p90 (latency.h)
  double chunk_age_ms = -1;       // now − observation of the newest accepted chunk; -1 before one
  int64_t deadline_misses = 0;
  int64_t chunks = 0, chunks_refused = 0, chunks_overwritten = 0;
};

struct TickOutput {
  io::msg::LoaderCommand command;  // header.stamp = the tick, frame_id "base_link"
  Mode mode = Mode::Stopped;
  bool mode_changed = false;
  bool publish_status = false;     // a transition, the first tick, or status_period since the last
  bool from_plan = false;          // the executor drove it (false: stop or hold)
  Action action{};                 // the executor's action before the limits (zeros when not from_plan)
};

// What the next inference should compute (see the extension point above).
struct InferenceRequest {
  int64_t obs_stamp_ns = 0;          // the tick the observation is built for
  ModelInput input;                  // masks the mode implies
  int64_t latency_estimate_ns = 0;
  bool guided = false;               // rtc: guide the first prefix_steps toward `prefix`
  int prefix_steps = 0;              // 0 = unguided (cold start, other executors)
  // Rows of `prefix` filled: the prefix_steps frozen ones, then the plan's
  // continuation for the solve's soft steps (up to rtc_soft_steps more).
  int prefix_rows = 0;
  std::array<Action, kMaxChunkSteps> prefix{};  // the current plan at obs_stamp + k·S, k < prefix_rows
};

enum class ChunkStatus : uint8_t {
  Accepted,   // published
  Replaced,   // published, replacing one the control thread had not taken
  BadSteps,   // steps outside 1..kMaxChunkSteps: dropped
  NonFinite,  // a NaN or infinite action: dropped
};

class Controller {
 public:
  explicit Controller(const ControllerConfig& config = {});

  void on_message(const MessageSummary& summary) noexcept;
  TickOutput tick(int64_t now_ns) noexcept;
  void fill_request(int64_t now_ns, InferenceRequest* out) const noexcept;
  const RuntimeStatus& status() const noexcept { return status_; }

  [[nodiscard]] ChunkStatus on_chunk(const Chunk& chunk) noexcept;  // inference thread

  const Watchdog& watchdog() const { return watchdog_; }
  const Executor& executor() const { return *executor_; }
  const LatencyEstimator& latency() const { return latency_; }
  const ControllerConfig& config() const { return config_; }

 private:
  void take_chunk(int64_t now_ns) noexcept;
  CommandValues command(int64_t now_ns, Mode mode, TickOutput* out) noexcept;

  ControllerConfig config_;
  Watchdog watchdog_;
  std::unique_ptr<Executor> executor_;
  LatencyEstimator latency_;
  LatestSlot<Chunk> slot_;
  RuntimeStatus status_;
  TickOutput out_;
  CommandValues prev_;
  bool driven_ = false;  // a command has come from a plan
  double measured_vx_, measured_articulation_;
  int64_t last_arrival_ns_ = -1, newest_obs_ns_ = 0;
  bool have_chunk_ = false, miss_counted_ = false;
  int64_t last_publish_ns_ = 0;
  bool published_ = false;
};

}  // namespace sensvla::runtime

// Chunk executors: from the policy's action chunks to one action per tick.
//
// A chunk (SPEC §1, §5) is A = 10 steps of the 6-vector
//
//   a = [vx (m/s), steer (rad), dx (m), dy (m), arm_rate (rad/s), bucket_rate (rad/s)]
//
// computed from the observation at t0 = obs_stamp_ns; step k is the action
// for time t0 + k·S, S = stride (5 ticks) · tick (40 ms) = 200 ms, so a
// chunk covers [t0, t0 + 9·S] = 1.8 s. Between steps the action is linear
// in time (u = (t − anchor) / S, k = floor(u): (1 − f)·a_k + f·a_{k+1});
// before step 0 it is step 0, after the last step the last step.
//
// Timing rules, shared by every executor:
//  - A chunk is *anchored* at its observation time, so the steps a late
//    chunk missed are skipped by their timestamps, never replayed.
//  - Cold start: a chunk adopted while the executor is idle (nothing
//    executed since construction or reset(): the machine has been held
//    still meanwhile) is anchored at the adopting tick instead, so its
//    first steps (the start from standstill) run however long inference
//    took.
//  - Newest observation wins: offer() refuses a chunk whose observation is
//    not newer than the newest offered one.
//
// Executors (`--executor`):
//  - receding (K = receding_steps, default 1): the current chunk runs until
//    K strided steps past its anchor (K·S), then the newest offered chunk
//    takes over at its first tick; no newer chunk: the current one goes on.
//  - ensemble: every chunk that covers the tick, blended with ACT's weights
//    w_i = exp(−m·i), i = 0 the *oldest* covering chunk (m = 0.01 as in ACT:
//    nearly uniform, the oldest weighted slightly more; m < 0 favours the
//    newest). Chunks past their last step leave; the newest always stays,
//    holding its last step when nothing covers the tick.
//  - rtc: switches to each new chunk at the first tick it is there (receding
//    with K = 0). The guided solve that makes consecutive chunks join — the
//    new chunk's first steps pinned to what this plan executes meanwhile,
//    prefix() — belongs to the policy layer.
//
// plan_at(t) is the current plan evaluated at t, as if no new chunk came:
// the source of rtc's prefix and of the "next D ticks" query.
//
// Units: ns, SPEC §1 physical units. Threading: one thread (the control
// thread); nothing allocates. Torch-free.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

namespace sensvla::runtime {

inline constexpr int kActionSize = 6;
enum ActionIndex : int { kVx = 0, kSteer = 1, kDx = 2, kDy = 3, kArmRate = 4, kBucketRate = 5 };
using Action = std::array<double, kActionSize>;  // SPEC §1 order and units
inline constexpr int kMaxChunkSteps = 16;

struct Chunk {
  int64_t obs_stamp_ns = 0;  // t0: the observation's tick; step k is for t0 + k·S
  int64_t arrival_ns = -1;   // clock time it became available; < 0: stamped by the tick that takes it
  int steps = 10;            // A, 1..kMaxChunkSteps
  std::array<Action, kMaxChunkSteps> actions{};  // [steps, 6] physical units
};

enum class ExecutorKind : uint8_t { Receding, Ensemble, Rtc };
// "receding" | "ensemble" | "rtc"; BadInput naming `where` otherwise.
ExecutorKind parse_executor_kind(const std::string& name, const std::string& where = "--executor");
const char* executor_kind_name(ExecutorKind kind);

struct ExecutorConfig {
  ExecutorKind kind = ExecutorKind::Receding;
  int64_t tick_ns = 40'000'000;  // 25 Hz (SPEC §1)
  int stride_ticks = 5;          // ticks between chunk steps (SPEC §1)
  int receding_steps = 1;        // K: strided steps run before switching (receding)
  double ensemble_m = 0.01;      // ACT's weight decay per chunk, oldest first
  int64_t step_ns() const { return tick_ns * stride_ticks; }
};

struct ExecutorCounters {
  int64_t offered = 0;       // accepted by offer()
  int64_t refused = 0;       // not newer than the newest offered, or malformed
  int64_t adopted = 0;       // chunks that started executing
  int64_t cold_starts = 0;   // of them, anchored at the adopting tick
  int64_t expired = 0;       // receding: past their last step when their turn came
};

class Executor {
 public:
  virtual ~Executor() = default;
  static std::unique_ptr<Executor> make(const ExecutorConfig& config);

  // Queues a chunk; false (ignored) when its observation is not newer than
  // the newest offered or its step count is outside 1..kMaxChunkSteps.
  bool offer(const Chunk& chunk) noexcept;
  // The action for the tick at t (t non-decreasing between calls): adopts
  // chunks by the executor's rule. false = no plan (idle, nothing offered).
  virtual bool action_at(int64_t t, Action* out) noexcept = 0;
  // The current plan at t without adopting anything. false = no plan.
  virtual bool plan_at(int64_t t, Action* out) const noexcept = 0;
  // Drops the plan; the next adopted chunk is a cold start. The newest
  // offered chunk not yet executed stays queued.
  virtual void reset() noexcept = 0;
  // No plan: nothing adopted since construction or reset().
  virtual bool idle() const noexcept = 0;
  // Observation time of the newest chunk in execution (meaningful unless idle).
  virtual int64_t plan_obs_ns() const noexcept = 0;

  // rtc: the current plan at the new chunk's step times t0_new + k·S for the
  // steps that execute before it arrives, k < d = ceil(latency / S), at most
  // `max`; returns d (0 without a plan: the solve is then unguided).
  int prefix(int64_t t0_new, int64_t latency_ns, Action* out, int max) const noexcept;
  // What the plan executes over the next `ticks` ticks: plan_at(now + j·tick),
  // j = 1..ticks; returns the count written (0 without a plan).
  int plan_ticks(int64_t now, int ticks, Action* out) const noexcept;

  const ExecutorConfig& config() const { return config_; }
  const ExecutorCounters& counters() const { return counters_; }

 protected:
  explicit Executor(const ExecutorConfig& config) : config_(config) {}
  // A chunk with the time its step 0 is played at.
  struct Anchored {
    Chunk chunk;
    int64_t anchor_ns = 0;
    int64_t last_ns(int64_t step_ns) const { return anchor_ns + (chunk.steps - 1) * step_ns; }
  };
  // Linear interpolation between strided steps at t (clamped to the ends).
  static void sample(const Anchored& a, int64_t t, int64_t step_ns, Action* out) noexcept;
  // Called by offer() with a chunk that passed the checks.
  virtual void queue(const Chunk& chunk) noexcept = 0;

  ExecutorConfig config_;
  ExecutorCounters counters_;

 private:
  int64_t newest_obs_ns_ = std::numeric_limits<int64_t>::min();
  bool any_offered_ = false;
};

}  // namespace sensvla::runtime

// The receding (and rtc) and ensemble executors of executor.h.
#include "runtime/executor.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace sensvla::runtime {
namespace {

// Current chunk until `switch_ns` past its anchor, then the newest offered.
// rtc is this with switch_ns = 0.
class RecedingExecutor final : public Executor {
 public:
  RecedingExecutor(const ExecutorConfig& config, int switch_steps)
      : Executor(config), switch_ns_(switch_steps * config.step_ns()) {}

  bool action_at(int64_t t, Action* out) noexcept override {
    const int64_t step = config_.step_ns();
    if (!has_current_) {
      if (!has_pending_) return false;
      current_ = {pending_, t};  // cold start: step 0 now
      has_pending_ = false;
      has_current_ = true;
      ++counters_.adopted;
      ++counters_.cold_starts;
    } else if (has_pending_ && t >= current_.anchor_ns + switch_ns_) {
      has_pending_ = false;
      if (pending_.obs_stamp_ns + (pending_.steps - 1) * step < t) {
        ++counters_.expired;
      } else {
        current_ = {pending_, pending_.obs_stamp_ns};
        ++counters_.adopted;
      }
    }
    sample(current_, t, step, out);
    return true;
  }

  bool plan_at(int64_t t, Action* out) const noexcept override {
    if (!has_current_) return false;
    const int64_t step = config_.step_ns();
    const Anchored next{pending_, pending_.obs_stamp_ns};
    if (has_pending_ && t >= current_.anchor_ns + switch_ns_ && next.last_ns(step) >= t) {
      sample(next, t, step, out);
    } else {
      sample(current_, t, step, out);
    }
    return true;
  }

  void reset() noexcept override { has_current_ = false; }
  bool idle() const noexcept override { return !has_current_; }
  int64_t plan_obs_ns() const noexcept override { return current_.chunk.obs_stamp_ns; }

 private:
  void queue(const Chunk& chunk) noexcept override {
    pending_ = chunk;
    has_pending_ = true;
  }

  int64_t switch_ns_;
  Anchored current_;
  bool has_current_ = false;
  Chunk pending_;
  bool has_pending_ = false;
};

// ACT temporal ensembling over the chunks that cover the tick.
class EnsembleExecutor final : public Executor {
 public:
  // Chunks kept; a 1.8 s chunk is covered by at most 1.8 s / (inference
  // period) others, 15 at 120 ms. Beyond it the oldest leaves early.
  static constexpr int kCapacity = 16;

  explicit EnsembleExecutor(const ExecutorConfig& config) : Executor(config) {
    for (int i = 0; i < kCapacity; ++i) weights_[i] = std::exp(-config.ensemble_m * i);
  }

  bool action_at(int64_t t, Action* out) noexcept override {
    if (!started_) {
      if (!has_pending_) return false;
      push({pending_, t});  // cold start: step 0 now
      has_pending_ = false;
      started_ = true;
      ++counters_.cold_starts;
    }
    // Chunks past their last step leave, oldest first; the newest stays.
    while (count_ > 1 && at(0).last_ns(config_.step_ns()) < t) pop_oldest();
    blend(t, out);
    return true;
  }

  bool plan_at(int64_t t, Action* out) const noexcept override {
    if (!started_) return false;
    blend(t, out);
    return true;
  }

  void reset() noexcept override {
    started_ = false;
    count_ = 0;
  }
  bool idle() const noexcept override { return !started_; }
  int64_t plan_obs_ns() const noexcept override { return count_ > 0 ? at(count_ - 1).chunk.obs_stamp_ns : 0; }

 private:
  void queue(const Chunk& chunk) noexcept override {
    if (!started_) {
      pending_ = chunk;
      has_pending_ = true;
    } else {
      push({chunk, chunk.obs_stamp_ns});  // a chunk already past its end never covers a tick
    }
  }

  const Anchored& at(int i) const { return ring_[static_cast<size_t>((first_ + i) % kCapacity)]; }
  void push(const Anchored& a) {
    if (count_ == kCapacity) pop_oldest();
    ring_[static_cast<size_t>((first_ + count_) % kCapacity)] = a;
    ++count_;
    ++counters_.adopted;
  }
  void pop_oldest() {
    first_ = (first_ + 1) % kCapacity;
    --count_;
  }

  // w_i = exp(-m i) over the covering chunks, i = 0 the oldest.
  void blend(int64_t t, Action* out) const noexcept {
    const int64_t step = config_.step_ns();
    Action sum{}, value;
    double weight_sum = 0;
    int i = 0;
    for (int j = 0; j < count_; ++j) {
      const Anchored& a = at(j);
      if (t < a.anchor_ns || t > a.last_ns(step)) continue;
      sample(a, t, step, &value);
      const double w = weights_[static_cast<size_t>(i++)];
      for (int c = 0; c < kActionSize; ++c) sum[c] += w * value[c];
      weight_sum += w;
    }
    if (i == 0) {  // nothing covers t: the newest chunk, clamped to its ends
      sample(at(count_ - 1), t, step, out);
      return;
    }
    for (int c = 0; c < kActionSize; ++c) (*out)[c] = sum[c] / weight_sum;
  }

  std::array<double, kCapacity> weights_{};
  std::array<Anchored, kCapacity> ring_{};
  int first_ = 0, count_ = 0;
  bool started_ = false;
  Chunk pending_;
  bool has_pending_ = false;
};

}  // namespace

ExecutorKind parse_executor_kind(const std::string& name, const std::string& where) {
  if (name == "receding") return ExecutorKind::Receding;
  if (name == "ensemble") return ExecutorKind::Ensemble;
  if (name == "rtc") return ExecutorKind::Rtc;
  throw Error(Error::Kind::BadInput, where + ": unknown executor '" + name + "' (expected receding, ensemble or rtc)");
}

const char* executor_kind_name(ExecutorKind kind) {
  switch (kind) {
    case ExecutorKind::Receding: return "receding";
    case ExecutorKind::Ensemble: return "ensemble";
    case ExecutorKind::Rtc: return "rtc";
  }
  return "?";
}

std::unique_ptr<Executor> Executor::make(const ExecutorConfig& config) {
  if (config.tick_ns <= 0 || config.stride_ticks <= 0) {
    throw Error(Error::Kind::BadInput, "executor: tick_ns and stride_ticks must be positive, got " +
                                           std::to_string(config.tick_ns) + " and " +
                                           std::to_string(config.stride_ticks));
  }
  switch (config.kind) {
    case ExecutorKind::Receding:
      if (config.receding_steps < 0) {
        throw Error(Error::Kind::BadInput,
                    "executor: receding_steps must be >= 0, got " + std::to_string(config.receding_steps));
      }
      return std::make_unique<RecedingExecutor>(config, config.receding_steps);
    case ExecutorKind::Rtc: return std::make_unique<RecedingExecutor>(config, 0);
    case ExecutorKind::Ensemble:
      if (!std::isfinite(config.ensemble_m)) throw Error(Error::Kind::BadInput, "executor: ensemble_m must be finite");
      return std::make_unique<EnsembleExecutor>(config);
  }
  throw Error(Error::Kind::Internal, "executor: unknown kind");
}

bool Executor::offer(const Chunk& chunk) noexcept {
  if (chunk.steps < 1 || chunk.steps > kMaxChunkSteps || (any_offered_ && chunk.obs_stamp_ns <= newest_obs_ns_)) {
    ++counters_.refused;
    return false;
  }
  any_offered_ = true;
  newest_obs_ns_ = chunk.obs_stamp_ns;
  ++counters_.offered;
  queue(chunk);
  return true;
}

void Executor::sample(const Anchored& a, int64_t t, int64_t step_ns, Action* out) noexcept {
  const auto& steps = a.chunk.actions;
  const int last = a.chunk.steps - 1;
  const int64_t du = t - a.anchor_ns;
  if (du <= 0) {
    *out = steps[0];
    return;
  }
  const int64_t k = du / step_ns;
  if (k >= last) {
    *out = steps[static_cast<size_t>(last)];
    return;
  }
  const double f = static_cast<double>(du - k * step_ns) / static_cast<double>(step_ns);
  const Action& lo = steps[static_cast<size_t>(k)];
  const Action& hi = steps[static_cast<size_t>(k + 1)];
  for (int c = 0; c < kActionSize; ++c) (*out)[c] = (1 - f) * lo[c] + f * hi[c];
}

int Executor::prefix(int64_t t0_new, int64_t latency_ns, Action* out, int max) const noexcept {
  if (idle() || latency_ns <= 0) return 0;
  const int64_t step = config_.step_ns();
  const int d = static_cast<int>(std::min<int64_t>({(latency_ns + step - 1) / step, max, kMaxChunkSteps}));
  for (int k = 0; k < d; ++k) plan_at(t0_new + k * step, &out[k]);
  return d;
}

int Executor::plan_ticks(int64_t now, int ticks, Action* out) const noexcept {
  if (idle()) return 0;
  for (int j = 1; j <= ticks; ++j) plan_at(now + j * config_.tick_ns, &out[j - 1]);
  return ticks;
}

}  // namespace sensvla::runtime

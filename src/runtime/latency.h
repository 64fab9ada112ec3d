// Inference latency estimate: the p90 (configurable quantile) of the last
// N = 20 latencies, so one spike raises it for at most N chunks and it then
// recovers (an estimate that only grows is a known failure of chunked
// runtimes, ../shared/design/runtime.md). Latency = chunk arrival − its
// observation stamp, in the runtime clock's ns.
//
// Cold start: the first latency (lazy initialisation, allocator warm-up,
// first kernel launches) is the estimate only until the first warm sample
// arrives; it never enters the window. The executor does not use this
// estimate to skip steps (it skips by timestamps, and a cold-start chunk is
// anchored at its adoption, executor.h); rtc sizes its guided prefix with
// it and /runtime/status reports it.
//
// Quantile: nearest rank, the ceil(q·n)-th smallest of the n in the window.
// Threading: one thread. No allocation (a fixed ring). Torch-free.
#pragma once

#include <array>
#include <cstdint>

namespace sensvla::runtime {

class LatencyEstimator {
 public:
  static constexpr int kMaxWindow = 64;
  // window in 1..kMaxWindow, quantile in (0, 1]; BadInput otherwise.
  explicit LatencyEstimator(int window = 20, double quantile = 0.9);

  void add(int64_t latency_ns) noexcept;
  int64_t estimate_ns() const noexcept;  // 0 before any sample
  int64_t last_ns() const noexcept { return last_; }
  int64_t samples() const noexcept { return samples_; }
  int window() const noexcept { return window_; }

 private:
  std::array<int64_t, kMaxWindow> ring_{};
  int window_, size_ = 0, next_ = 0;
  double quantile_;
  int64_t cold_ = 0, last_ = 0, samples_ = 0;
};

}  // namespace sensvla::runtime

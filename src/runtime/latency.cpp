// The windowed latency quantile of latency.h.
#include "runtime/latency.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace sensvla::runtime {

LatencyEstimator::LatencyEstimator(int window, double quantile) : window_(window), quantile_(quantile) {
  if (window < 1 || window > kMaxWindow) {
    throw Error(Error::Kind::BadInput,
                "latency window: expected 1.." + std::to_string(kMaxWindow) + " chunks, got " + std::to_string(window));
  }
  if (!(quantile > 0 && quantile <= 1)) {
    throw Error(Error::Kind::BadInput, "latency quantile: expected a value in (0, 1], got " + std::to_string(quantile));
  }
}

void LatencyEstimator::add(int64_t latency_ns) noexcept {
  last_ = latency_ns;
  if (samples_++ == 0) {
    cold_ = latency_ns;  // held apart: the estimate until a warm sample comes
    return;
  }
  ring_[static_cast<size_t>(next_)] = latency_ns;
  next_ = (next_ + 1) % window_;
  size_ = std::min(size_ + 1, window_);
}

int64_t LatencyEstimator::estimate_ns() const noexcept {
  if (size_ == 0) return cold_;
  std::array<int64_t, kMaxWindow> sorted;
  std::copy_n(ring_.begin(), size_, sorted.begin());
  const int rank = std::max(1, static_cast<int>(std::ceil(quantile_ * size_ - 1e-9)));
  std::nth_element(sorted.begin(), sorted.begin() + (rank - 1), sorted.begin() + size_);
  return sorted[static_cast<size_t>(rank - 1)];
}

}  // namespace sensvla::runtime

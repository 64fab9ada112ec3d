// Normalisation statistics from samples: a per-component accumulator of
// count, mean/std (Welford, in double), min/max and the 1 %/99 % quantiles
// (exact: every value is kept and the quantile linearly interpolated between
// order statistics, numpy's default), producing core/norm_stats.h's
// NormStats. State statistics take s(t0) of each sample (the history holds
// the same states again, shifted); action statistics take every step of
// every chunk, so action `count` is samples * A. Torch-free.
#pragma once

#include <string>
#include <vector>

#include "core/norm_stats.h"

namespace sensvla::data {

class StatsAccumulator {
 public:
  explicit StatsAccumulator(std::vector<std::string> names);
  // One vector of names.size() values; non-finite values throw BadInput naming `where`.
  void add(const float* values, const std::string& where);
  int64_t count() const { return count_; }
  // Throws BadInput when nothing was added (a statistic of no data is no statistic).
  ComponentStats finish(const std::string& what) const;

 private:
  std::vector<std::string> names_;
  int64_t count_ = 0;
  std::vector<double> mean_, m2_;
  std::vector<std::vector<float>> values_;  // by component
};

// q in [0, 1] of `sorted` (ascending, non-empty), linear between order statistics.
double quantile(const std::vector<float>& sorted, double q);

}  // namespace sensvla::data

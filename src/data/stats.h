// Normalisation statistics from samples: a per-component accumulator of
// count, mean/std (Welford, in double), min/max and the 1 %/99 % quantiles
// (exact: every value is kept and the quantile linearly interpolated between
// order statistics, numpy's default), producing core/norm_stats.h's
// NormStats. State statistics take s(t0) of each sample (the history holds
// the same states again, shifted); action statistics take every step of
// every chunk, so action `count` is samples * A.
//
// std is floored per component at a physical resolution (std_floor): a
// component that barely varies in the training split (an IMU axis on flat
// ground, the boom in a driving-only dataset) would otherwise be divided by
// a near-zero std, turning sensor noise into z-scores of 1e5 and more; that
// blows up gradients (the history encoder's reached 1e29 on hand-built
// recordings) and makes the loss meaningless. Torch-free.
#pragma once

#include <string>
#include <vector>

#include "core/norm_stats.h"

namespace sensvla::data {

// The smallest std a component is given (its unit's resolution: 0.05 m/s,
// 0.01 rad/s, 0.05 m/s^2, 0.01 rad, 0.01 m), by component name
// (kStateNames / kActionNames); kMinStd for an unknown name.
double std_floor(const std::string& name);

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

// Statistics accumulator (see stats.h).
#include "data/stats.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace sensvla::data {

StatsAccumulator::StatsAccumulator(std::vector<std::string> names)
    : names_(std::move(names)), mean_(names_.size(), 0.0), m2_(names_.size(), 0.0), values_(names_.size()) {}

void StatsAccumulator::add(const float* values, const std::string& where) {
  for (size_t c = 0; c < names_.size(); ++c)
    if (!std::isfinite(values[c])) throw_bad_input(where + ": component '" + names_[c] + "' is not finite");
  ++count_;
  for (size_t c = 0; c < names_.size(); ++c) {
    const double x = values[c];
    const double delta = x - mean_[c];
    mean_[c] += delta / static_cast<double>(count_);
    m2_[c] += delta * (x - mean_[c]);
    values_[c].push_back(values[c]);
  }
}

double quantile(const std::vector<float>& sorted, double q) {
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double u = pos - static_cast<double>(lo);
  return static_cast<double>(sorted[lo]) + u * (static_cast<double>(sorted[hi]) - sorted[lo]);
}

ComponentStats StatsAccumulator::finish(const std::string& what) const {
  if (count_ == 0) throw_bad_input(what + ": no training samples to compute normalisation statistics from");
  ComponentStats s;
  s.names = names_;
  s.count = count_;
  for (size_t c = 0; c < names_.size(); ++c) {
    std::vector<float> v = values_[c];
    std::sort(v.begin(), v.end());
    s.mean.push_back(mean_[c]);
    // Population std; a constant component gets kMinStd so z-scores stay finite.
    s.std.push_back(std::max(std::sqrt(m2_[c] / static_cast<double>(count_)), kMinStd));
    s.min.push_back(v.front());
    s.max.push_back(v.back());
    s.q01.push_back(quantile(v, 0.01));
    s.q99.push_back(quantile(v, 0.99));
  }
  return s;
}

}  // namespace sensvla::data

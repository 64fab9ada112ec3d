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

double std_floor(const std::string& name) {
  auto ends_with = [&](const char* suffix) {
    const size_t n = std::char_traits<char>::length(suffix);
    return name.size() >= n && name.compare(name.size() - n, n, suffix) == 0;
  };
  if (name == "vx") return 0.05;                                     // m/s
  if (name == "yaw_rate" || name == "arm_rate" || name == "bucket_rate") return 0.01;  // rad/s
  if (name == "steer") return 0.01;                                  // rad
  if (name == "dx" || name == "dy") return 0.01;                     // m per step
  if (ends_with("_ax") || ends_with("_ay") || ends_with("_az")) return 0.05;  // m/s^2
  if (ends_with("_wx") || ends_with("_wy") || ends_with("_wz")) return 0.01;  // rad/s
  return kMinStd;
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
    // Population std, floored at the component's physical resolution.
    s.std.push_back(std::max(std::sqrt(m2_[c] / static_cast<double>(count_)), std_floor(names_[c])));
    s.min.push_back(v.front());
    s.max.push_back(v.back());
    s.q01.push_back(quantile(v, 0.01));
    s.q99.push_back(quantile(v, 0.99));
  }
  return s;
}

}  // namespace sensvla::data

// Order statistics of repeated timings, the one definition the benchmarks
// report with. Header-only, torch-free.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace sensvla::bench {

// The middle value (the mean of the middle two for an even count); 0 when empty.
inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The value below which a fraction q of the values lie (nearest rank); 0 when empty.
inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace sensvla::bench

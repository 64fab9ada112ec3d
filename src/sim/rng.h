// Deterministic random streams for the simulator.
//
// Every random decision of a sequence draws from a named stream whose seed
// is a hash of (dataset seed, sequence index, stream name). Streams never
// share state, so a sequence's bytes do not depend on which thread runs it,
// on --jobs, or on how many numbers another stream consumed (e.g. a dropped
// camera frame does not shift the lidar noise).
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace sensvla::sim {

inline uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// FNV-1a of the name mixed with the seed and index through splitmix64.
inline uint64_t stream_seed(uint64_t seed, uint64_t index, const std::string& name) {
  uint64_t h = 0xCBF29CE484222325ull;
  for (unsigned char c : name) h = (h ^ c) * 0x100000001B3ull;
  uint64_t s = seed ^ (index * 0xD1B54A32D192ED03ull) ^ h;
  splitmix64(s);
  return splitmix64(s);
}

// xoshiro256** (Blackman & Vigna): fast, 256-bit state, good statistics.
class Rng {
 public:
  explicit Rng(uint64_t seed = 1) {
    for (auto& w : s_) w = splitmix64(seed);
  }
  Rng(uint64_t seed, uint64_t index, const std::string& name) : Rng(stream_seed(seed, index, name)) {}

  uint64_t next() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0], s_[3] ^= s_[1], s_[1] ^= s_[2], s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int integer(int lo, int hi) { return lo + static_cast<int>(uniform() * (hi - lo + 1)); }  // [lo, hi]
  bool chance(double p) { return uniform() < p; }
  // Box-Muller, caching the second value.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = uniform();
    while (u <= 0) u = uniform();
    const double r = std::sqrt(-2.0 * std::log(u)), a = 2 * M_PI * uniform();
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }
  double normal(double mean, double sigma) { return mean + sigma * normal(); }
  // Sensor noise in the hot loops: a standard normal from a fixed table of
  // 65536 quantiles (exact to the table's resolution, tails cut at ~4.3
  // sigma), 4 draws per 64-bit output.
  double fast_normal() {
    if (fast_left_ == 0) fast_bits_ = next(), fast_left_ = 4;
    const uint16_t i = static_cast<uint16_t>(fast_bits_);
    fast_bits_ >>= 16, --fast_left_;
    return table_[i];
  }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static const float* normal_table();
  const float* table_ = normal_table();
  uint64_t s_[4];
  uint64_t fast_bits_ = 0;
  int fast_left_ = 0;
  double spare_ = 0;
  bool has_spare_ = false;
};

// Quantiles of N(0, 1) at (i + 0.5) / 65536 by bisection on erfc: no
// random state, identical on every platform with IEEE doubles.
inline const float* Rng::normal_table() {
  static const std::vector<float> table = [] {
    std::vector<float> t(65536);
    for (size_t i = 0; i < t.size(); ++i) {
      const double p = (i + 0.5) / t.size();
      double lo = -10, hi = 10;
      for (int k = 0; k < 60; ++k) {
        const double mid = 0.5 * (lo + hi);
        (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
      }
      t[i] = static_cast<float>(0.5 * (lo + hi));
    }
    return t;
  }();
  return table.data();
}

// Deterministic value noise in [0, 1) from integer lattice coordinates; used
// for surface texture and wall roughness so they need no stored state.
inline double hash01(int64_t a, int64_t b, uint64_t salt = 0) {
  uint64_t s = static_cast<uint64_t>(a) * 0x9E3779B97F4A7C15ull ^ static_cast<uint64_t>(b) * 0xC2B2AE3D27D4EB4Full ^ salt;
  return static_cast<double>(splitmix64(s) >> 11) * 0x1.0p-53;
}

}  // namespace sensvla::sim

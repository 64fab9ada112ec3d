// Deterministic random streams for the simulator.
//
// Every random decision of a sequence draws from a named stream whose seed
// is a hash of (dataset seed, sequence index, stream name). Streams never
// share state, so a sequence's bytes do not depend on which thread runs it,
// on --jobs, or on how many numbers another stream consumed (e.g. a dropped
// camera frame does not shift the lidar noise).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>
#if defined(__SSE2__) && defined(__x86_64__)
#include <emmintrin.h>
#endif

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

  uint64_t next() { return step(s_[0], s_[1], s_[2], s_[3]); }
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
  // Sensor noise in the hot loops: a standard normal by Marsaglia and
  // Tsang's ziggurat (128 layers, full tails, about 2.5 KB of tables that
  // stay in L1). The layer index and the 32-bit abscissa come from separate
  // bits of one draw (Doornik's fix for their correlation); 98.8 % of draws
  // end at the first comparison.
  double fast_normal() {
    return ziggurat_normal(ziggurat(), [this] { return next(); });
  }
  // Sensor noise where the far tails do not matter (camera pixels, lidar
  // range and intensity): the sum of one draw's eight bytes, centred and
  // scaled to unit variance (Irwin-Hall with n = 8: mean 1020, variance
  // 8 (256^2 - 1) / 12 = 43690). Its share beyond 1 and 2 sigma is within
  // 4 % of the normal's; its tails are lighter (0.61 of the normal's beyond
  // 3 sigma) and end at 4.88 sigma (10-15 levels of an 8-bit pixel, 7-10 cm
  // of lidar range). One draw and a few integer operations, where the
  // ziggurat costs about twice that (docs/sim.md).
  double bounded_normal() { return byte_sum_normal(next()); }
  // n draws of bounded_normal(), in order, into out, with the state in
  // locals for the whole batch (a camera frame's per-pixel noise).
  void bounded_normals(double* out, size_t n) {
    uint64_t s0 = s_[0], s1 = s_[1], s2 = s_[2], s3 = s_[3];
    for (size_t i = 0; i < n; ++i) out[i] = byte_sum_normal(step(s0, s1, s2, s3));
    s_[0] = s0, s_[1] = s1, s_[2] = s2, s_[3] = s3;
  }

 private:
  struct Ziggurat {
    static constexpr double kR = 3.442619855899;       // start of the tail
    static constexpr double kV = 9.91256303526217e-3;  // area of each layer
    uint32_t k[128];
    double w[128], f[128];
  };
  static const Ziggurat& ziggurat();
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  // One xoshiro256** step on the state (s0, s1, s2, s3).
  static uint64_t step(uint64_t& s0, uint64_t& s1, uint64_t& s2, uint64_t& s3) {
    const uint64_t result = rotl(s1 * 5, 7) * 9;
    const uint64_t t = s1 << 17;
    s2 ^= s0, s3 ^= s1, s1 ^= s2, s0 ^= s3;
    s2 ^= t;
    s3 = rotl(s3, 45);
    return result;
  }
  static double byte_sum_normal(uint64_t bits) {
#if defined(__SSE2__) && defined(__x86_64__)
    // One psadbw (the sum of the eight bytes' distances from zero); the
    // 64-bit move into an SSE register needs x86-64.
    const __m128i sad = _mm_sad_epu8(_mm_cvtsi64_si128(static_cast<long long>(bits)), _mm_setzero_si128());
    const int sum = _mm_cvtsi128_si32(sad);
#else
    constexpr uint64_t kEven = 0x00FF00FF00FF00FFull;
    const uint64_t pairs = (bits & kEven) + ((bits >> 8) & kEven);  // four 16-bit sums of two bytes
    const auto sum = static_cast<int>((pairs * 0x0001000100010001ull) >> 48);  // their total, <= 2040
#endif
    return (sum - 1020) * 0.004784196154532612;  // 1 / sqrt(43690)
  }
  // fast_normal()'s ziggurat, taking its 64-bit words from next().
  template <class Next>
  static double ziggurat_normal(const Ziggurat& z, Next&& next) {
    auto uniform = [&] { return static_cast<double>(next() >> 11) * 0x1.0p-53; };
    for (;;) {
      const uint64_t bits = next();
      const int32_t hz = static_cast<int32_t>(bits >> 32);
      const int iz = static_cast<int>(bits & 127);
      const double x = hz * z.w[iz];
      if (static_cast<uint32_t>(hz < 0 ? -static_cast<int64_t>(hz) : hz) < z.k[iz]) return x;
      if (iz == 0) {  // the tail beyond r, by Marsaglia's exponential method
        double tx, ty;
        do {
          tx = -std::log(1.0 - uniform()) / Ziggurat::kR;
          ty = -std::log(1.0 - uniform());
        } while (ty + ty < tx * tx);
        return hz > 0 ? Ziggurat::kR + tx : -Ziggurat::kR - tx;
      }
      if (z.f[iz] + uniform() * (z.f[iz - 1] - z.f[iz]) < std::exp(-0.5 * x * x)) return x;
    }
  }
  uint64_t s_[4];
  double spare_ = 0;
  bool has_spare_ = false;
};

// Ziggurat tables (Marsaglia & Tsang 2000, "The Ziggurat Method for
// Generating Random Variables", 128 layers): no random state, identical on
// every platform with IEEE doubles and the same libm.
inline const Rng::Ziggurat& Rng::ziggurat() {
  static const Ziggurat table = [] {
    Ziggurat z;
    const double m = 2147483648.0;  // 2^31
    double dn = Ziggurat::kR, tn = dn;
    const double q = Ziggurat::kV / std::exp(-0.5 * dn * dn);
    z.k[0] = static_cast<uint32_t>((dn / q) * m);
    z.k[1] = 0;
    z.w[0] = q / m, z.w[127] = dn / m;
    z.f[0] = 1.0, z.f[127] = std::exp(-0.5 * dn * dn);
    for (int i = 126; i >= 1; --i) {
      dn = std::sqrt(-2.0 * std::log(Ziggurat::kV / dn + std::exp(-0.5 * dn * dn)));
      z.k[i + 1] = static_cast<uint32_t>((dn / tn) * m);
      tn = dn;
      z.f[i] = std::exp(-0.5 * dn * dn);
      z.w[i] = dn / m;
    }
    return z;
  }();
  return table;
}

// Deterministic value noise in [0, 1) from integer lattice coordinates; used
// for surface texture and wall roughness so they need no stored state.
inline double hash01(int64_t a, int64_t b, uint64_t salt = 0) {
  uint64_t s = static_cast<uint64_t>(a) * 0x9E3779B97F4A7C15ull ^ static_cast<uint64_t>(b) * 0xC2B2AE3D27D4EB4Full ^ salt;
  return static_cast<double>(splitmix64(s) >> 11) * 0x1.0p-53;
}

}  // namespace sensvla::sim

// splitmix64 (Steele, Lea, Flood 2014): a 64-bit mixing step used to derive
// independent seeds from (seed, epoch, position, draw) tuples, and the two
// derivations the data loader, the trainer and BEV pretraining share.
// Torch-free.
#pragma once

#include <cstdint>

namespace sensvla {

inline uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// The seed of one independent stream of `seed`: an epoch's shuffle (stream
// = the epoch), a named draw (stream = a constant).
inline uint64_t derive_seed(uint64_t seed, uint64_t stream) { return splitmix64(seed ^ splitmix64(stream)); }

// The seed of one sample's random draws: a function of (seed, epoch, the
// sample's position in the epoch over all ranks) only, so a sample draws
// the same values whatever the batch size, the gradient accumulation, the
// number of loader workers or of ranks.
inline uint64_t sample_seed(uint64_t seed, int64_t epoch, uint64_t global_position) {
  return derive_seed(seed, static_cast<uint64_t>(epoch) * 0x100000001b3ull + global_position);
}

}  // namespace sensvla

// Timings of the lidar path, shared by `sensvla bench pillars` and
// bench/lidar: pillarisation of a synthetic cloud by the CPU fast path, the
// tensor-op path and (as the reference measured in the same run) the naive
// loop; optionally the encoder forward to B and the BEV tokens for the
// config's grid, on the CPU or a CUDA device.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "core/config.h"
#include "lidar/pillars.h"

namespace sensvla::lidar {

struct PillarBenchOptions {
  int64_t points = 300000;
  int threads = 1;          // at::set_num_threads for the run
  int repeats = 20;         // timed runs per path, after one warm-up
  bool reference = true;    // time the naive loop too (3 runs)
  bool encoder = false;     // time encoder forward and BEV tokens (batch 1)
  std::string device = "cpu";  // cpu | cuda (tensor path, encoder, tokens)
  uint64_t seed = 0;
};

struct PillarBenchResult {
  int64_t points = 0, pillars = 0;
  PillarStats stats;
  double cpu_ms_median = 0;
  // Thread CPU time of the calling thread: the load-independent cost when
  // threads == 1 (a busy machine stretches wall time, not this).
  double cpu_thread_ms_median = 0, reference_thread_ms_median = 0, encoder_thread_ms_median = 0;
  double tensor_ms_median = 0;   // on options.device
  double reference_ms_median = 0;  // 0 when not measured
  double encoder_ms_median = 0, tokens_ms_median = 0, path_ms_median = 0;  // 0 when not measured
  int64_t bev_channels = 0, bev_height = 0, bev_width = 0;
};

// `tick` is called after every timed run (progress bars).
PillarBenchResult run_pillar_bench(const Config& config, const PillarBenchOptions& options,
                                   const std::function<void()>& tick = {});

// Number of timed runs run_pillar_bench makes with these options.
int64_t pillar_bench_runs(const PillarBenchOptions& options);

}  // namespace sensvla::lidar

// What the `tiny` training step consumes, for the dataset benchmark's
// "loader >= 3x training" target: a few real optimizer steps of
// train::train (configs/tiny.toml, the trainer's own loader and defaults)
// on the benchmark's recordings, with a random tiny Qwen3-VL (the real
// tokenizer) and, for sensvla, a randomly initialised PointPillars encoder,
// written the way the demo and the tests write them.
//
// The rate is read from the run's metrics.jsonl (samples per second of
// each optimizer step, wall time, loader wait included), as the median
// over the steps after the first `warmup`. While the loader keeps ahead of
// the step its prefetched batches are waiting and the figure is the step's
// own consumption; were the loader slower, the figure would drop to the
// loader's rate and the ratio to about 1, which the benchmark then reports
// as "not met" — it cannot overstate the margin that way.
#pragma once

#include <string>
#include <vector>

namespace sensvla::bench {

struct TrainRate {
  std::string model;                 // baseline | sensvla
  std::vector<double> step_rates;    // samples/s of every step, from metrics.jsonl
  double samples_per_s = 0;          // median over steps after the warm-up
  double run_seconds = 0;            // train::train wall time (setup, steps, checkpoint)
};

// Runs `steps` optimizer steps of each model on the recordings in data_dir;
// scratch (VLM, encoder, run dirs) goes under work_dir. `tokenizer` is the
// Qwen3 tokenizer.json ("" = the copy in third_party).
std::vector<TrainRate> measure_tiny_training(const std::string& data_dir, const std::string& work_dir,
                                             const std::string& tokenizer, int steps, int warmup);

}  // namespace sensvla::bench

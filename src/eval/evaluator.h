// `sensvla eval`: runs a trained policy checkpoint over the test split of a
// dataset (the sequences neither training nor checkpoint selection saw;
// `split` = Val scores validation instead) under every robustness ablation
// of SPEC §7, and writes the metrics (metrics.h), the tables (report.h) and
// optionally every prediction.
//
//   OUT/metrics.json      metrics_to_json + {"model", "checkpoint", "data", "seed", ...}
//   OUT/report.md         Table I (full), Table II (every ablation), per-step RMSE
//   OUT/table1.csv, table2.csv, per_step.csv
//   OUT/predictions.jsonl one line per (sample, ablation, draw), physical units
//
// Protocol decisions (docs/eval.md):
//  - The dataset is indexed with the checkpoint's own data config and split
//    (the split file given, else the hash split of data.split_seed), and its
//    training-split statistics must equal the checkpoint's: a checkpoint
//    evaluated on data it was not trained with is refused unless
//    `allow_other_data` (then the checkpoint's statistics are used as saved).
//  - Noise: draw k of the sample at position i of the scored split's order gets
//    its own [A, 6] standard normal draw from a generator seeded with
//    (seed, i, k), independent of the batch size; every ablation sees the same
//    draws, so Δ× compares like with like. The headline figures are those of
//    draw 0, the one chunk the controller executes; with K > 1 the mean of
//    the K chunks and the best of them are reported beside (metrics.h).
//  - Ablations are applied where they act: img-blur (Gaussian, blur_sigma
//    pixels, after the training resize) and no-cam in the data pipeline, plus
//    the model's masks for no-cam, no-bev and no-state-hist. The baseline has
//    no BEV pathway, so `no-bev` is skipped for it (the tables show "–").
//  - The views are resized as the checkpoint's trainer did (state.json
//    trainer.image_width/height), and EMA weights are used when present.
//
// The output directory is written in a staging directory and renamed into
// place at the end, so a failed run leaves nothing behind.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "data/split.h"
#include "eval/metrics.h"

namespace sensvla::eval {

// The SPEC §7 ablations in the paper's order.
const std::vector<std::string>& all_ablations();

struct EvalOptions {
  std::string checkpoint_dir;
  std::string data_dir;
  std::string split_file;  // "" = the checkpoint's hash split
  data::Split split = data::Split::Test;  // the split scored
  std::string out_dir;
  std::vector<std::string> ablations = all_ablations();
  int draws = 1;               // K noise draws per sample (draw mean and best-of-K beside draw 0 when > 1)
  int64_t seed = -1;           // noise seed; < 0: the checkpoint's flow.noise_seed
  double blur_sigma = 3.0;     // img-blur Gaussian sigma in pixels
  int64_t stride = 1;          // > 1: every stride-th sample of the split (neighbouring ticks are 40 ms apart)
  int64_t max_samples = 0;     // 0: the whole split (after the stride); else its first N samples
  int batch_size = 0;          // 0: the checkpoint's train.batch_size
  bool save_predictions = false;
  bool allow_other_data = false;
  // Reads the data once per ablation with the ablation applied in the data
  // pipeline, recomputing every token (the tests' reference for the default
  // path, which reads each batch once and derives every ablation from it).
  bool reference_path = false;
  std::string device = "cpu";
  int threads = 0;  // torch intra-op threads (0: leave)
  int workers = 2;  // loader threads
  bool quiet = false;
};


// Runs the evaluation and writes OUT. Returns the metrics.json document
// (with "model", "checkpoint", "data", "split", "scored_split", "sequences"
// {"train", "val", "test"}, "scored_sequences", "seed", "draws", "samples",
// "split_samples", "ablations", "seconds", "out").
nlohmann::json evaluate(const EvalOptions& options);

// Writes report.md, the CSVs and metrics.json of one model's metrics.json
// document into `dir` (used by evaluate and by the demo).
void write_eval_files(const nlohmann::json& metrics, const std::string& dir);

}  // namespace sensvla::eval

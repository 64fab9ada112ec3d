// `sensvla demo` / `make demo`: the project's main job in one command. On
// simulated data it reproduces the paper's comparison end to end:
//
//   1 simulate   loading and driving sequences (sim/simulator.h)
//   2 index      the dataset, a train / validation / test split with both
//                task groups in validation and in test
//   3 vlm        a small random Qwen3-VL checkpoint (no weights can be
//                downloaded here) with the real Qwen3 tokenizer
//   4 bev        pretrain the PointPillars encoder on /ground_truth/bev
//   5 baseline   train the camera-only baseline (tiny config), once per
//                training seed
//   6 sensvla    train sensVLA with the frozen pretrained BEV encoder, as many
//                seeds
//   7 eval       every trained model on the test split, every ablation
//                (predictions of the first seed's saved); the findings decided
//                by sequence-bootstrap intervals on the seeds' mean, and the
//                spread across seeds (eval/seeds.h)
//   8 pictures   BEV + cameras with both paths, per-sequence traces
//   9 report     OUT/report.md (eval/report.h renders it from demo.json):
//                Table I and II side by side with 95 % intervals, the three
//                findings of the paper as "holds", "does not hold" or "not
//                distinguishable at 95 %", the discard report,
//                pictures, timing of every stage
//
// Orchestration only: each stage calls the library entry point of its own
// command (sim, data, vlm, lidar, train, eval), so this layer sits above
// all of them and nothing below depends on it.
//
// Layout of OUT (default runs/demo): data/, split.json, vlm/, bev/,
// train/{baseline,sensvla}/, eval/{baseline,sensvla}/ (the first seed's:
// pictures and closed loop use these), seeds/<seed>/{train,eval}/<model>/
// (the other seeds'), cache/ (frozen encoder outputs shared by every
// training run), pictures/, closed_loop/, report.md, demo.json. A rerun replaces a previous demo directory; a
// directory that is not one is refused.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace sensvla::pipeline {

struct DemoScale {
  std::string name;
  int loading_sequences = 0, driving_sequences = 0;
  int val_per_group = 0;   // sequences of each group held out for validation (checkpoint selection)
  int test_per_group = 0;  // sequences of each group held out for the report
  double duration_s = 0;  // per sequence
  int64_t bev_steps = 0;
  int64_t train_steps = 0;  // 0: the config's epochs
  int64_t val_every = 0;
  int64_t val_batches = 0;
  int64_t viz_every = 1;    // trace every N-th kept tick
  int64_t eval_stride = 1;  // evaluate every N-th validation sample
  int64_t vision_steps = 0;  // vision-tower pretraining on the camera labels (0: the tower stays random)
  int drive_episodes = 0;    // closed loop: episodes per model, scenario and fault (0: no closed-loop stage)
  double drive_duration_s = 0;
  int training_seeds = 1;    // each model trained and evaluated with seeds S, S+1, ... (findings on their mean)
};

// "quick" (under 15 minutes on 2 cores), "full" (what the README's results
// come from) or "smoke" (every stage in a few minutes: the demo's own test).
DemoScale demo_scale(const std::string& name);

struct DemoOptions {
  std::string scale = "quick";
  std::string out_dir = "runs/demo";
  std::string config = "";     // default configs/tiny.toml (beside the sources)
  std::string tokenizer = "";  // default: the npm package's tokenizer.json
  uint64_t seed = 0;
  int jobs = 0;                // simulation threads (0: hardware threads)
  bool quiet = false;          // no progress bars (stage lines still go to stderr)
};

// Runs every stage; returns demo.json
// {"scale", "scale_settings", "out", "machine", "date", "seed", "config", "simulation", "data", "vlm", "bev",
//  "train", "eval", "findings", "pictures", "stages": [{"name", "seconds"}], "seconds", "report"}.
nlohmann::json run_demo(const DemoOptions& options);

}  // namespace sensvla::pipeline

// `sensvla bench policy` (and bench/policy/bench_policy in model-only
// builds): end-to-end Policy::act latency and its stages for a config, on a
// freshly written policy checkpoint with random weights (a random Qwen3-VL
// in the Hugging Face layout, fresh trainable weights, saved and loaded
// back through Policy::load: the same path a trained checkpoint takes).
//
// Input: two RGB views (default 384×384), a 24-word prompt, state and
// history, a cloud of `points` points uniform over the lidar grid (sensvla
// only; a random frozen PointPillars encoder is written beside the VLM). Stages: preprocess,
// vit, decoder, history, bev, expert (solve, prepared keys/values),
// postprocess, and vlm = vit + decoder. The VLM runs as one forward inside
// act; `vit` is measured by running the vision tower alone on the same
// pixels right after, and `decoder` is median(vlm) − median(vit). Reference in the same run: the expert solve
// recomputing the cross-attention keys/values at every evaluation.
//
// `guided` > 0: also times act() with real-time chunking's guidance
// (policy.h Guidance, defaults: 2 soft steps, β = 5) from a prefix of
// `guided` frozen steps taken from the unguided chunk (its steps 1.., the
// plan one step on), interleaved with the unguided calls so both see the
// same machine load.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace sensvla::policy {

struct PolicyBenchOptions {
  std::string config = "tiny";  // configs/NAME.toml or a path
  std::string device = "cpu";
  std::string model = "sensvla";  // sensvla | baseline
  int repeats = 20;
  int warmup = 3;
  int64_t image_size = 384;  // both views, square
  int64_t points = 60000;
  std::string tokenizer;  // tokenizer.json; default: the copy in third_party
  bool quiet = false;     // no progress bar
  int guided = 0;         // frozen prefix steps of the guided act() timed beside; 0 = not timed
};

struct PolicyBenchResult {
  std::string config, device, model, solver;
  int64_t steps = 0, evaluations = 0, visual_tokens = 0, context_tokens = 0;
  std::vector<std::pair<std::string, double>> stages_ms;  // medians
  double act_ms_median = 0, act_ms_p90 = 0, act_ms_min = 0;
  double solve_uncached_ms_median = 0;  // reference: keys/values recomputed per evaluation
  double setup_s = 0;                   // writing + loading the random checkpoint
  int64_t rss_growth_kb = 0;            // VmRSS after the last act minus after the warm-up
  int guided_prefix_steps = 0;          // 0: the guided act() was not timed
  double guided_act_ms_median = 0, guided_expert_ms_median = 0;
};

PolicyBenchResult run_policy_bench(const PolicyBenchOptions& options);
std::string policy_bench_json(const PolicyBenchResult& result);  // one JSON document
std::string policy_bench_text(const PolicyBenchResult& result);  // human summary

}  // namespace sensvla::policy

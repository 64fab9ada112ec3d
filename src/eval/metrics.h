// Evaluation metrics of SPEC §7 on predicted and ground-truth action chunks
// in physical units. Torch-free, so the numbers can be recomputed from a
// predictions.jsonl file alone.
//
// For a set of records (one per sample, ablation and sampling draw):
//  - per-component RMSE over every step of every chunk (vx m/s, steer rad,
//    dx m, dy m, arm_rate rad/s, bucket_rate rad/s), and "dx+dy" =
//    sqrt(mean(e_dx^2 + e_dy^2)), the RMSE of the 2-D displacement error;
//  - rollout errors of the ego path (running sum of (dx, dy) over the chunk):
//    FDE = mean over samples of |path_pred(A) - path_true(A)| after the last
//    step, ADE = mean over samples and steps of |path_pred(k) - path_true(k)|;
//  - the same RMSEs per horizon step k = 0..A-1;
//  - agg_z = mean over the six components of the z-space RMSE (each
//    component's RMSE divided by its training-split std);
//  - delta_x = agg_z(ablation) / agg_z(full), per model.
// Groups: "aggregate" (every sample), "loading", "driving" (task groups).
// With K draws per sample there are three views of the same predictions:
//  - "ablations", the headline: draw 0 alone, the one chunk the controller
//    would execute (a robot runs one sample, not an average of several);
//  - "draw_mean": the element-wise mean of the K chunks of a sample, scored
//    as one prediction (how much of the single draw's error is its spread);
//  - "best_of_k": per sample, the draw with the lowest z-space MSE against
//    the truth (an oracle: it looks at the answer).
// Per operator phase (phase.h, from the prompt at t0): the executed draw's
// metrics of each ablation split by phase group; the groups partition the
// records, so their record-weighted mean squared errors give the aggregate's.
// Every view also keeps per-sequence sums (SequenceSums), from which any
// figure above except the per-step RMSE is recomputed over a resampled set
// of sequences (bootstrap.h).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/norm_stats.h"

namespace sensvla::eval {

constexpr int kChunk = 10;  // actions per chunk (SPEC §1)
using Chunk = std::array<std::array<double, kActionDim>, kChunk>;

// Metric keys of the six components, in SPEC order, then the displacement.
extern const std::array<const char*, kActionDim> kComponentKeys;  // vx steer dx dy arm_rate bucket_rate
constexpr const char* kDisplacementKey = "dx+dy";

// The id of a sample in predictions.jsonl, viz and reports:
// "<sequence>@<t0 in ns>", e.g. "seq_0003@12400000000".
std::string sample_id(const std::string& sequence, int64_t t0_ns);

struct PredictionRecord {
  std::string sample;      // sample id
  std::string sequence;
  std::string task_group;  // loading | driving
  std::string ablation;    // full | img-blur | no-state-hist | no-bev | no-cam
  int draw = 0;            // sampling draw 0..K-1
  std::string phase;       // phase group (phase.h); "" = unknown
  Chunk predicted{}, ground_truth{};
};

struct GroupMetrics {
  std::map<std::string, double> rmse;  // the six components + "dx+dy"
  std::vector<std::map<std::string, double>> rmse_per_step;  // [kChunk]
  double fde = 0, ade = 0;
  double agg_z = 0;
  int64_t samples = 0;  // records that contributed (samples x draws for "mean")
  std::vector<double> se;  // summed squared error per component (phase groups only, else empty)
};

// Sums over the records of one sequence (physical units): squared errors
// per component and of the displacement over every step, FDE and ADE
// summed over records, and the record count.
struct SequenceSums {
  std::string task_group;
  int64_t records = 0;
  std::array<double, kActionDim> se{};
  double se_disp = 0, fde = 0, ade = 0;
};

struct AblationMetrics {
  std::map<std::string, GroupMetrics> groups;  // aggregate, loading, driving (when present)
  double agg_z = 0;    // of the aggregate group
  double delta_x = 0;  // agg_z / agg_z(full); 0 when there is no full
  std::map<std::string, SequenceSums> sequences;  // by sequence name
};

struct EvalMetrics {
  std::map<std::string, AblationMetrics> ablations;  // the headline: draw 0, the executed one
  std::map<std::string, AblationMetrics> draw_mean;  // only when some sample has > 1 draw
  std::map<std::string, AblationMetrics> best_of_k;  // only when some sample has > 1 draw
  // ablation -> phase group -> metrics of draw 0 (rmse_per_step left empty)
  std::map<std::string, std::map<std::string, GroupMetrics>> phases;
  int draws = 1;
};

// Computes everything above. `stats` gives the std of each action component
// for z-space. Throws BadInput on non-finite values, naming the sample.
EvalMetrics compute_metrics(const std::vector<PredictionRecord>& records, const ComponentStats& action_stats);

// metrics.json layout:
// {"ablations": {"<name>": {"groups": {"aggregate": {"rmse": {...}, "fde", "ade", "samples", "agg_z",
//   "rmse_per_step": [...]}, ...}, "agg_z", "delta_x",
//   "per_sequence": {"<sequence>": {"task_group", "records", "se": [6], "se_disp", "fde_sum", "ade_sum"}}}},
//  "draw_mean": {...}, "best_of_k": {...}, "draws": K, "headline": "draw 0 (the executed draw)",
//  "diagnostics": {"phases": {"<ablation>": {"<phase group>": {"rmse", "fde", "ade", "agg_z", "samples",
//    "se": [6] summed squared errors}}}}}
// (the evaluator adds diagnostics.layers, the expert's gates and BEV attention shares).
nlohmann::json metrics_to_json(const EvalMetrics& metrics);

// predictions.jsonl: one JSON object per line, {"sample", "sequence",
// "task_group", "ablation", "draw", "phase", "predicted": 10x6, "ground_truth": 10x6}
// ("phase" optional on reading).
nlohmann::json record_to_json(const PredictionRecord& record);
PredictionRecord record_from_json(const nlohmann::json& j, const std::string& where);
std::vector<PredictionRecord> read_predictions(const std::string& path);

// The "per_sequence" object of one ablation back as sums; `where` names it in errors.
std::map<std::string, SequenceSums> sequence_sums_from_json(const nlohmann::json& per_sequence, const std::string& where);

}  // namespace sensvla::eval

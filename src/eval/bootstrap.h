// Confidence intervals for the evaluation's figures by resampling test
// SEQUENCES (a percentile bootstrap), and the paper's findings decided by
// them. Samples 40 ms apart within one recording are far from independent,
// so the unit of resampling is the sequence: each resample draws, within
// every task group, as many sequences as the group has, with replacement,
// and recomputes every figure from the per-sequence sums that `sensvla eval`
// writes (metrics.h, "per_sequence"). Stratifying by group keeps both groups
// in every resample, so a loading figure is defined in each of them.
//
// All models are resampled together (the same sequences, the same weights),
// so an interval of a difference between two models is paired: what both
// models find hard on a sequence cancels out. A model scored on other
// sequences than the first is refused.
//
// Verdicts: a claim "x < 0" holds when the whole interval lies below 0,
// does not hold when it lies wholly above, and is "not distinguishable at
// 95 %" otherwise. Torch-free.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "eval/metrics.h"
#include "eval/report.h"

namespace sensvla::eval {

struct Interval {
  double estimate = 0;    // on every sequence once (the table's figure)
  double low = 0, high = 0;  // percentile bounds at the bootstrap's level
};

enum class Verdict { Holds, DoesNotHold, NotDistinguishable };
// "holds" | "does not hold" | "not distinguishable at 95 %" (the level as given)
std::string verdict_name(Verdict v, double level = 0.95);
// The verdict on the claim "difference < 0".
Verdict verdict_below_zero(const Interval& difference);

struct BootstrapOptions {
  int resamples = 2000;  // percentile bounds move by < 1 % of their width beyond this
  double level = 0.95;
  uint64_t seed = 0;
};

class SequenceBootstrap;

// A figure of one model as it is on one resample (weights per sequence).
class MetricView {
 public:
  // `key`: a component (vx, steer, dx, dy, arm_rate, bucket_rate), "dx+dy",
  // "fde", "ade" or "agg_z", of `group` (aggregate, loading, driving). NaN
  // where the group has no records.
  double figure(size_t model, const std::string& ablation, const std::string& group, const std::string& key) const;
  // agg_z(ablation) / agg_z(full) of the aggregate group.
  double delta_x(size_t model, const std::string& ablation) const;

 private:
  friend class SequenceBootstrap;
  MetricView(const SequenceBootstrap& b, const std::vector<double>& w) : boot_(b), weights_(w) {}
  const SequenceBootstrap& boot_;
  const std::vector<double>& weights_;
};

using Quantity = std::function<double(const MetricView&)>;

class SequenceBootstrap {
 public:
  // Reads each model's per-sequence sums and action std ("action_std") and
  // draws the resamples once. BadInput (naming the file) when a document
  // lacks them or scores other sequences than the first model.
  explicit SequenceBootstrap(const std::vector<ModelMetrics>& models, const BootstrapOptions& options = {});

  Interval interval(const Quantity& quantity) const;
  // The quantity on every sequence once (an interval's estimate), without resampling.
  double estimate(const Quantity& quantity) const;
  size_t sequences() const { return names_.size(); }
  // Fewest test sequences any task group has: resampling within a group of
  // one cannot vary it, so below 2 the intervals carry no uncertainty.
  size_t smallest_group() const { return smallest_group_; }
  const BootstrapOptions& options() const { return options_; }
  bool has(size_t model, const std::string& ablation) const;
  // has() for every one of `models`.
  bool has_all(const std::vector<size_t>& models, const std::string& ablation) const;

 private:
  friend class MetricView;
  struct Model {
    std::map<std::string, std::vector<SequenceSums>> ablations;  // [sequence index]
    std::vector<double> action_std;
    std::string source;
  };
  const std::vector<SequenceSums>& sums(size_t model, const std::string& ablation) const;

  BootstrapOptions options_;
  std::vector<std::string> names_, groups_;  // sequence names and task groups, in one order
  std::vector<Model> models_;
  std::vector<std::vector<double>> resamples_;  // [resample][sequence]: how often it was drawn
  size_t smallest_group_ = 0;
};

// Whether every document carries the per-sequence sums intervals need.
bool has_sequence_sums(const std::vector<ModelMetrics>& models);

// "1.266 [1.201, 1.330]"
std::string format_interval(const Interval& i, int decimals);

// Table I with an interval in every cell and, for each later model, its
// relative change against the first with the interval of that change.
std::string table1_interval_markdown(const std::vector<ModelMetrics>& models, const SequenceBootstrap& boot,
                                     const std::string& ablation = "full");
// Table II: Agg and Δ× with intervals, a column pair per model, then the
// difference of each later model's Δ× from the first's.
std::string table2_interval_markdown(const std::vector<ModelMetrics>& models, const SequenceBootstrap& boot);

// The paper's three findings on models[baseline] and models[sensvla]:
// [{"claim", "verdict", "numbers", "difference": {"estimate", "low", "high"}}].
nlohmann::json paper_findings(const std::vector<ModelMetrics>& models, const SequenceBootstrap& boot, size_t baseline,
                              size_t sensvla);
// One of the paper's findings as the difference it rests on, negative when
// it holds: sensVLA's figure minus the baseline's (against_baseline) or
// 1 minus sensVLA's. Each side is a list of models (one per training seed)
// whose figures are averaged.
struct PaperFinding {
  std::string claim;
  std::string ablation;  // every model the figure is read from must have been scored under it
  std::function<double(const MetricView&, size_t model)> figure;
  bool against_baseline = true;
  std::string label;     // before a side's figure in the finding's numbers
  std::string unit;      // after it
};
struct FindingSides {
  std::vector<size_t> baseline, sensvla;  // model indices of the bootstrap
};
// The three findings, in the paper's order.
const std::vector<PaperFinding>& paper_finding_definitions();
bool finding_applies(const PaperFinding& f, const SequenceBootstrap& boot, const FindingSides& sides);
double finding_difference(const PaperFinding& f, const MetricView& v, const FindingSides& sides);

// The same findings on the mean over training seeds: models[baselines[k]]
// and models[sensvla[k]] are the two models trained with seed k, and each
// side's figure is the mean of its runs' figures in every resample, so the
// intervals carry the test sequences' variation for the seed-averaged
// models (seed-to-seed spread: eval/seeds.h). One seed gives the above.
nlohmann::json paper_findings(const std::vector<ModelMetrics>& models, const SequenceBootstrap& boot,
                              const std::vector<size_t>& baselines, const std::vector<size_t>& sensvla);

}  // namespace sensvla::eval

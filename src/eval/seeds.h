// Spread across training seeds. The sequence bootstrap (bootstrap.h) says
// how much a figure would move on other test sequences for the models at
// hand; retraining with another seed moves it too, and with the demo's
// tiny models and short schedules that can be the larger effect. Each
// quantity below is computed once per training seed (on all test
// sequences) and summarised as mean ± the half-width of a two-sided
// Student-t interval, mean ± t(1 − α/2, n − 1) · s / √n, with s the sample
// standard deviation over the n seeds. Torch-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "eval/report.h"

namespace sensvla::eval {

// Two-sided Student-t quantile t(1 − (1 − level)/2, dof) for level 0.90,
// 0.95 or 0.99 and dof ≥ 1 (BadInput otherwise).
double student_t_quantile(double level, int dof);

struct SeedInterval {
  std::vector<double> values;  // one per seed, in seed order
  double mean = 0;
  double sd = 0;               // sample standard deviation (n − 1); 0 for one seed
  double half_width = 0;       // NaN for one seed: no spread can be estimated
  double low() const { return mean - half_width; }
  double high() const { return mean + half_width; }
};

// BadInput when `values` is empty.
SeedInterval across_seeds(const std::vector<double>& values, double level = 0.95);

// "0, 1, 2".
std::string seed_list_text(const std::vector<uint64_t>& seeds);

// "1.234 ± 0.056" (or "1.234" for one seed).
std::string format_seed_interval(const SeedInterval& i, int decimals);

// The demo's seed summary. baselines[k] and sensvla[k] are the metrics of
// the models trained with seeds[k] (test split, every ablation):
// {"seeds", "level",
//  "rows": [{"quantity", "baseline": SeedInterval, "sensvla": SeedInterval}]
//          (Agg of every ablation, Δ× of every ablation but full, loading and driving v_x RMSE, FDE),
//  "findings": [{"claim", "difference": SeedInterval, "verdict"}]
//          (the differences paper_findings rests on, one value per seed; verdict from the t interval)}
// with SeedInterval as {"values", "mean", "sd", "low", "high"}.
nlohmann::json seed_summary(const std::vector<ModelMetrics>& baselines, const std::vector<ModelMetrics>& sensvla,
                            const std::vector<uint64_t>& seeds, double level = 0.95);

// That summary as Markdown: one table of the rows, one of the findings.
std::string seed_summary_markdown(const nlohmann::json& summary);

}  // namespace sensvla::eval

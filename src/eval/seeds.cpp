// Spread across training seeds (see seeds.h).
#include "eval/seeds.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/format.h"
#include "eval/bootstrap.h"

namespace sensvla::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

nlohmann::json interval_json(const SeedInterval& i) {
  auto finite_or_null = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"values", i.values}, {"mean", i.mean}, {"sd", i.sd}, {"low", finite_or_null(i.low())},
          {"high", finite_or_null(i.high())}};
}

SeedInterval interval_from_json(const nlohmann::json& j) {
  SeedInterval i;
  i.values = j.at("values").get<std::vector<double>>();
  i.mean = j.at("mean").get<double>();
  i.sd = j.at("sd").get<double>();
  i.half_width = j.at("high").is_null() ? kNaN : j.at("high").get<double>() - i.mean;
  return i;
}

std::string values_text(const SeedInterval& i, int decimals) {
  std::string s;
  for (double v : i.values) s += (s.empty() ? "" : ", ") + format_fixed(v, decimals);
  return s;
}

}  // namespace

double student_t_quantile(double level, int dof) {
  // t(0.95), t(0.975), t(0.995) for 1..30 degrees of freedom; the normal's beyond.
  static const double t90[] = {6.314, 2.920, 2.353, 2.132, 2.015, 1.943, 1.895, 1.860, 1.833, 1.812,
                               1.796, 1.782, 1.771, 1.761, 1.753, 1.746, 1.740, 1.734, 1.729, 1.725,
                               1.721, 1.717, 1.714, 1.711, 1.708, 1.706, 1.703, 1.701, 1.699, 1.697};
  static const double t95[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                               2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                               2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  static const double t99[] = {63.657, 9.925, 5.841, 4.604, 4.032, 3.707, 3.499, 3.355, 3.250, 3.169,
                               3.106,  3.055, 3.012, 2.977, 2.947, 2.921, 2.898, 2.878, 2.861, 2.845,
                               2.831,  2.819, 2.807, 2.797, 2.787, 2.779, 2.771, 2.763, 2.756, 2.750};
  if (dof < 1) throw_bad_input("t quantile: " + std::to_string(dof) + " degrees of freedom, expected at least 1");
  const double* table = nullptr;
  double normal = 0;
  if (std::fabs(level - 0.90) < 1e-9) table = t90, normal = 1.645;
  if (std::fabs(level - 0.95) < 1e-9) table = t95, normal = 1.960;
  if (std::fabs(level - 0.99) < 1e-9) table = t99, normal = 2.576;
  if (!table) throw_bad_input("t quantile: level " + format_fixed(level, 3) + ", expected 0.90, 0.95 or 0.99");
  return dof <= 30 ? table[dof - 1] : normal;
}

SeedInterval across_seeds(const std::vector<double>& values, double level) {
  if (values.empty()) throw_bad_input("seed interval: no values");
  SeedInterval i;
  i.values = values;
  for (double v : values) i.mean += v;
  i.mean /= double(values.size());
  if (values.size() < 2) {
    i.half_width = kNaN;
    return i;
  }
  double ss = 0;
  for (double v : values) ss += (v - i.mean) * (v - i.mean);
  const int n = static_cast<int>(values.size());
  i.sd = std::sqrt(ss / double(n - 1));
  i.half_width = student_t_quantile(level, n - 1) * i.sd / std::sqrt(double(n));
  return i;
}

std::string seed_list_text(const std::vector<uint64_t>& seeds) {
  std::string s;
  for (uint64_t v : seeds) s += (s.empty() ? "" : ", ") + std::to_string(v);
  return s;
}

std::string format_seed_interval(const SeedInterval& i, int decimals) {
  if (!std::isfinite(i.half_width)) return format_fixed(i.mean, decimals);
  return format_fixed(i.mean, decimals) + " ± " + format_fixed(i.half_width, decimals);
}

nlohmann::json seed_summary(const std::vector<ModelMetrics>& baselines, const std::vector<ModelMetrics>& sensvla,
                            const std::vector<uint64_t>& seeds, double level) {
  if (baselines.empty() || baselines.size() != sensvla.size() || seeds.size() != baselines.size())
    throw_bad_input("seed summary: " + std::to_string(baselines.size()) + " baseline runs, " +
                    std::to_string(sensvla.size()) + " sensVLA runs and " + std::to_string(seeds.size()) +
                    " seeds, expected one of each per seed");
  const size_t n = seeds.size();
  std::vector<ModelMetrics> all(baselines.begin(), baselines.end());
  all.insert(all.end(), sensvla.begin(), sensvla.end());
  const SequenceBootstrap boot(all);  // only its estimates (every test sequence once) are read
  // A per-model figure for each seed of one side (models first .. first + n - 1).
  using PerModel = std::function<double(const MetricView&, size_t)>;
  auto side = [&](size_t first, const PerModel& f) {
    std::vector<double> v;
    for (size_t k = 0; k < n; ++k) v.push_back(boot.estimate([&](const MetricView& m) { return f(m, first + k); }));
    return v;
  };
  auto models_from = [&](size_t first) {
    std::vector<size_t> list;
    for (size_t k = 0; k < n; ++k) list.push_back(first + k);
    return list;
  };
  nlohmann::json rows = nlohmann::json::array();
  auto add_row = [&](const std::string& name, const PerModel& f, const std::string& ablation) {
    nlohmann::json row = {{"quantity", name}};
    for (const auto& [model, first] : {std::pair<const char*, size_t>{"baseline", 0}, {"sensvla", n}})
      row[model] = boot.has_all(models_from(first), ablation) ? interval_json(across_seeds(side(first, f), level))
                                                              : nlohmann::json(nullptr);
    rows.push_back(row);
  };
  nlohmann::json names = {{"ablations", nlohmann::json::object()}};
  for (const auto& m : all)
    for (const auto& a : ablation_order(*m.metrics)) names["ablations"][a] = true;
  const auto ablations = ablation_order(names);
  for (const auto& a : ablations)
    add_row("Agg " + a, [a](const MetricView& v, size_t m) { return v.figure(m, a, "aggregate", "agg_z"); }, a);
  for (const auto& a : ablations)
    if (a != "full") add_row("Δ× " + a, [a](const MetricView& v, size_t m) { return v.delta_x(m, a); }, a);
  for (const char* g : {"loading", "driving"})
    add_row(std::string("v_x RMSE ") + g + " (m/s)",
            [g](const MetricView& v, size_t m) { return v.figure(m, "full", g, "vx"); }, "full");
  add_row("FDE (m)", [](const MetricView& v, size_t m) { return v.figure(m, "full", "aggregate", "fde"); }, "full");

  // The differences the paper's findings rest on, one per seed (paired: the two models of one seed).
  nlohmann::json findings = nlohmann::json::array();
  for (const PaperFinding& f : paper_finding_definitions()) {
    std::vector<double> difference;
    for (size_t k = 0; k < n; ++k) {
      const FindingSides sides{{k}, {n + k}};
      if (!finding_applies(f, boot, sides)) break;
      difference.push_back(boot.estimate([&](const MetricView& v) { return finding_difference(f, v, sides); }));
    }
    if (difference.size() != n) continue;
    const SeedInterval i = across_seeds(difference, level);
    std::string verdict = "one seed: no spread";
    if (std::isfinite(i.half_width)) verdict = verdict_name(verdict_below_zero({i.mean, i.low(), i.high()}), level);
    findings.push_back({{"claim", f.claim}, {"difference", interval_json(i)}, {"verdict", verdict}});
  }
  return {{"seeds", seeds}, {"level", level}, {"rows", rows}, {"findings", findings}};
}

std::string seed_summary_markdown(const nlohmann::json& summary) {
  std::ostringstream s;
  const std::string seed_list = seed_list_text(summary.at("seeds").get<std::vector<uint64_t>>());
  s << "| quantity | baseline (mean ± " << format_fixed(100 * summary.at("level").get<double>(), 0)
    << " %) | baseline per seed | sensVLA (mean ± " << format_fixed(100 * summary.at("level").get<double>(), 0)
    << " %) | sensVLA per seed |\n|---|---:|---:|---:|---:|\n";
  for (const auto& row : summary.at("rows")) {
    s << "| " << row.at("quantity").get<std::string>() << " |";
    for (const char* model : {"baseline", "sensvla"}) {
      if (row.at(model).is_null()) {
        s << " – | – |";
        continue;
      }
      const SeedInterval i = interval_from_json(row.at(model));
      s << " " << format_seed_interval(i, 3) << " | " << values_text(i, 3) << " |";
    }
    s << "\n";
  }
  s << "\n| finding (difference it rests on) | mean ± " << format_fixed(100 * summary.at("level").get<double>(), 0)
    << " % over seeds | per seed (" << seed_list << ") | across seeds |\n|---|---:|---:|---|\n";
  for (const auto& f : summary.at("findings")) {
    const SeedInterval i = interval_from_json(f.at("difference"));
    s << "| " << f.at("claim").get<std::string>() << " | " << format_seed_interval(i, 3) << " | " << values_text(i, 3)
      << " | " << f.at("verdict").get<std::string>() << " |\n";
  }
  return s.str();
}

}  // namespace sensvla::eval

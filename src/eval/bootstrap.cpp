// Sequence bootstrap, interval tables and the paper's findings (see bootstrap.h).
#include "eval/bootstrap.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/format.h"
#include "core/norm_stats.h"
#include "core/splitmix.h"

namespace sensvla::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kGroups[] = {"aggregate", "loading", "driving"};

// Linear interpolation between order statistics of sorted values.
double quantile(const std::vector<double>& sorted, double q) {
  const double pos = q * double(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (pos - double(lo)) * (sorted[hi] - sorted[lo]);
}

const nlohmann::json& member(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw_bad_input(where + ": missing key '" + key + "'");
  return j[key];
}

std::string signed_fixed(double v, int decimals) { return (v >= 0 ? "+" : "") + format_fixed(v, decimals); }

}  // namespace

std::string verdict_name(Verdict v, double level) {
  switch (v) {
    case Verdict::Holds: return "holds";
    case Verdict::DoesNotHold: return "does not hold";
    case Verdict::NotDistinguishable: return "not distinguishable at " + format_fixed(100 * level, 0) + " %";
  }
  return "?";
}

Verdict verdict_below_zero(const Interval& d) {
  if (d.high < 0) return Verdict::Holds;
  if (d.low > 0) return Verdict::DoesNotHold;
  return Verdict::NotDistinguishable;
}

bool has_sequence_sums(const std::vector<ModelMetrics>& models) {
  for (const auto& m : models) {
    if (!m.metrics->contains("action_std") || !m.metrics->contains("ablations")) return false;
    for (const auto& [name, a] : (*m.metrics)["ablations"].items())
      if (!a.contains("per_sequence")) return false;
  }
  return !models.empty();
}

SequenceBootstrap::SequenceBootstrap(const std::vector<ModelMetrics>& models, const BootstrapOptions& options)
    : options_(options) {
  if (models.empty()) throw_bad_input("bootstrap: no models");
  if (options.resamples < 10) throw_bad_input("bootstrap: " + std::to_string(options.resamples) + " resamples, expected at least 10");
  if (!(options.level > 0 && options.level < 1)) throw_bad_input("bootstrap: level must be in (0, 1)");
  for (const auto& m : models) {
    Model model;
    model.source = m.source;
    for (const auto& v : member(*m.metrics, "action_std", m.source)) model.action_std.push_back(v.get<double>());
    if (model.action_std.size() != kActionDim) throw_bad_input(m.source + ": 'action_std' must be 6 numbers");
    for (const auto& [name, a] : member(*m.metrics, "ablations", m.source).items()) {
      const auto sums = sequence_sums_from_json(member(a, "per_sequence", m.source + ": ablations." + name),
                                                m.source + ": ablations." + name + ".per_sequence");
      if (names_.empty())
        for (const auto& [seq, s] : sums) names_.push_back(seq), groups_.push_back(s.task_group);
      std::vector<SequenceSums> ordered;
      for (const auto& seq : names_) {
        auto it = sums.find(seq);
        if (it == sums.end() || sums.size() != names_.size())
          throw_bad_input(m.source + ": ablations." + name + " scores other sequences than " + models[0].source +
                          " (compare models on one test split)");
        ordered.push_back(it->second);
      }
      model.ablations[name] = std::move(ordered);
    }
    models_.push_back(std::move(model));
  }
  // Stratified by task group: each resample keeps every group's size.
  std::map<std::string, std::vector<size_t>> members;
  for (size_t i = 0; i < groups_.size(); ++i) members[groups_[i]].push_back(i);
  smallest_group_ = members.empty() ? 0 : names_.size();
  for (const auto& [group, list] : members) smallest_group_ = std::min(smallest_group_, list.size());
  uint64_t state = splitmix64(options.seed ^ 0x626f6f74ull);  // "boot"
  resamples_.assign(static_cast<size_t>(options.resamples), std::vector<double>(names_.size(), 0.0));
  for (auto& weights : resamples_)
    for (const auto& [group, list] : members)
      for (size_t k = 0; k < list.size(); ++k) weights[list[(state = splitmix64(state)) % list.size()]] += 1.0;
}

bool SequenceBootstrap::has(size_t model, const std::string& ablation) const {
  return model < models_.size() && models_[model].ablations.count(ablation) > 0;
}

bool SequenceBootstrap::has_all(const std::vector<size_t>& models, const std::string& ablation) const {
  return std::all_of(models.begin(), models.end(), [&](size_t m) { return has(m, ablation); });
}

const std::vector<SequenceSums>& SequenceBootstrap::sums(size_t model, const std::string& ablation) const {
  auto it = models_.at(model).ablations.find(ablation);
  if (it == models_[model].ablations.end())
    throw_bad_input(models_[model].source + ": no ablation '" + ablation + "'");
  return it->second;
}

double SequenceBootstrap::estimate(const Quantity& quantity) const {
  const std::vector<double> ones(names_.size(), 1.0);
  return quantity(MetricView(*this, ones));
}

Interval SequenceBootstrap::interval(const Quantity& quantity) const {
  Interval out;
  out.estimate = estimate(quantity);
  std::vector<double> values;
  values.reserve(resamples_.size());
  for (const auto& w : resamples_) {
    const double v = quantity(MetricView(*this, w));
    if (std::isfinite(v)) values.push_back(v);
  }
  if (values.empty()) return {out.estimate, kNaN, kNaN};
  std::sort(values.begin(), values.end());
  const double tail = (1.0 - options_.level) / 2.0;
  out.low = quantile(values, tail);
  out.high = quantile(values, 1.0 - tail);
  return out;
}

double MetricView::figure(size_t model, const std::string& ablation, const std::string& group,
                          const std::string& key) const {
  const auto& sums = boot_.sums(model, ablation);
  double records = 0, se_disp = 0, fde = 0, ade = 0;
  std::array<double, kActionDim> se{};
  for (size_t i = 0; i < sums.size(); ++i) {
    if (weights_[i] == 0 || (group != "aggregate" && boot_.groups_[i] != group)) continue;
    const double w = weights_[i];
    records += w * double(sums[i].records);
    for (int d = 0; d < kActionDim; ++d) se[d] += w * sums[i].se[d];
    se_disp += w * sums[i].se_disp, fde += w * sums[i].fde, ade += w * sums[i].ade;
  }
  if (records == 0) return kNaN;
  const double steps = records * kChunk;
  if (key == "fde") return fde / records;
  if (key == "ade") return ade / records;
  if (key == kDisplacementKey) return std::sqrt(se_disp / steps);
  if (key == "agg_z") {
    std::array<double, kActionDim> z{};
    for (int d = 0; d < kActionDim; ++d) z[d] = z_rmse(std::sqrt(se[d] / steps), boot_.models_[model].action_std[d]);
    return agg_z(z);
  }
  for (int d = 0; d < kActionDim; ++d)
    if (key == kComponentKeys[d]) return std::sqrt(se[d] / steps);
  throw_bad_input("bootstrap: unknown figure '" + key + "'");
}

double MetricView::delta_x(size_t model, const std::string& ablation) const {
  return figure(model, ablation, "aggregate", "agg_z") / figure(model, "full", "aggregate", "agg_z");
}

std::string format_interval(const Interval& i, int decimals) {
  if (!std::isfinite(i.low)) return format_fixed(i.estimate, decimals);
  return format_fixed(i.estimate, decimals) + " [" + format_fixed(i.low, decimals) + ", " +
         format_fixed(i.high, decimals) + "]";
}

namespace {

std::vector<std::string> table1_keys() {
  std::vector<std::string> c(kComponentKeys.begin(), kComponentKeys.end());
  c.push_back(kDisplacementKey);
  c.push_back("fde");
  c.push_back("ade");
  return c;
}

// "+2.3 % [-1.0, +5.5]": the relative change of model m against r, in percent.
std::string relative_interval(const SequenceBootstrap& boot, size_t m, size_t r, const std::string& ablation,
                              const std::string& group, const std::string& key) {
  const Interval i = boot.interval([&](const MetricView& v) {
    const double ref = v.figure(r, ablation, group, key);
    return 100.0 * (v.figure(m, ablation, group, key) - ref) / ref;
  });
  if (!std::isfinite(i.low)) return signed_fixed(i.estimate, 1) + " %";
  return signed_fixed(i.estimate, 1) + " % [" + signed_fixed(i.low, 1) + ", " + signed_fixed(i.high, 1) + "]";
}

}  // namespace

std::string table1_interval_markdown(const std::vector<ModelMetrics>& models, const SequenceBootstrap& boot,
                                     const std::string& ablation) {
  std::ostringstream s;
  const auto keys = table1_keys();
  s << "| group | model |";
  for (const auto& k : keys) s << " " << (k == "fde" ? "FDE" : k == "ade" ? "ADE" : k) << " |";
  s << "\n|---|---|";
  for (size_t i = 0; i < keys.size(); ++i) s << "---:|";
  s << "\n";
  for (const char* group : kGroups) {
    if (!std::isfinite(boot.interval([&](const MetricView& v) { return v.figure(0, ablation, group, "vx"); }).estimate))
      continue;
    for (size_t mi = 0; mi < models.size(); ++mi) {
      s << "| " << group << " | " << models[mi].name << " |";
      for (const auto& k : keys)
        s << " " << format_interval(boot.interval([&](const MetricView& v) { return v.figure(mi, ablation, group, k); }), 3)
          << " |";
      s << "\n";
      if (mi == 0) continue;
      s << "| " << group << " | Δ vs " << models[0].name << " |";
      for (const auto& k : keys) s << " " << relative_interval(boot, mi, 0, ablation, group, k) << " |";
      s << "\n";
    }
  }
  return s.str();
}

std::string table2_interval_markdown(const std::vector<ModelMetrics>& models, const SequenceBootstrap& boot) {
  std::ostringstream s;
  s << "| ablation |";
  for (const auto& m : models) s << " " << m.name << " Agg | " << m.name << " Δ× |";
  for (size_t mi = 1; mi < models.size(); ++mi) s << " Δ× " << models[mi].name << " − " << models[0].name << " |";
  s << "\n|---|";
  for (size_t i = 0; i < models.size(); ++i) s << "---:|---:|";
  for (size_t mi = 1; mi < models.size(); ++mi) s << "---:|";
  s << "\n";
  nlohmann::json all = {{"ablations", nlohmann::json::object()}};
  for (const auto& m : models)
    for (const auto& name : ablation_order(*m.metrics)) all["ablations"][name] = true;
  for (const auto& ablation : ablation_order(all)) {
    s << "| " << ablation << " |";
    for (size_t mi = 0; mi < models.size(); ++mi) {
      if (!boot.has(mi, ablation)) {
        s << " – | – |";
        continue;
      }
      s << " " << format_interval(boot.interval([&](const MetricView& v) { return v.figure(mi, ablation, "aggregate", "agg_z"); }), 3)
        << " | " << format_interval(boot.interval([&](const MetricView& v) { return v.delta_x(mi, ablation); }), 2) << " |";
    }
    for (size_t mi = 1; mi < models.size(); ++mi) {
      if (!boot.has(mi, ablation) || !boot.has(0, ablation) || ablation == "full") {
        s << " – |";
        continue;
      }
      s << " " << format_interval(boot.interval([&](const MetricView& v) { return v.delta_x(mi, ablation) - v.delta_x(0, ablation); }), 3)
        << " |";
    }
    s << "\n";
  }
  return s.str();
}

namespace {

nlohmann::json finding(const SequenceBootstrap& boot, const std::string& claim, const Interval& difference,
                       std::string numbers) {
  // With a single test sequence in a group the resamples cannot vary and
  // the "interval" is a point: no finding can be decided from it.
  const bool decidable = boot.smallest_group() >= 2;
  const Verdict v = decidable ? verdict_below_zero(difference) : Verdict::NotDistinguishable;
  if (!decidable) numbers += "; a task group has a single test sequence, so the interval carries no uncertainty";
  return {{"claim", claim},
          {"verdict", verdict_name(v, boot.options().level)},
          {"holds", v == Verdict::Holds},
          {"numbers", numbers},
          {"difference", {{"estimate", difference.estimate}, {"low", difference.low}, {"high", difference.high}}}};
}

}  // namespace

nlohmann::json paper_findings(const std::vector<ModelMetrics>& models, const SequenceBootstrap& boot, size_t b,
                              size_t o) {
  return paper_findings(models, boot, std::vector<size_t>{b}, std::vector<size_t>{o});
}

const std::vector<PaperFinding>& paper_finding_definitions() {
  static const std::vector<PaperFinding> all = {
      {"sensVLA's v_x RMSE on the loading group is below the baseline's", "full",
       [](const MetricView& v, size_t m) { return v.figure(m, "full", "loading", "vx"); }, true, "", " m/s"},
      {"sensVLA's no-cam Δ× is below the baseline's", "no-cam",
       [](const MetricView& v, size_t m) { return v.delta_x(m, "no-cam"); }, true, "", ""},
      {"sensVLA's no-bev Δ× is above 1.0 (the model relies on the BEV tokens)", "no-bev",
       [](const MetricView& v, size_t m) { return v.delta_x(m, "no-bev"); }, false, "no-bev Δ× ", ""}};
  return all;
}

namespace {

double side_mean(const PaperFinding& f, const MetricView& v, const std::vector<size_t>& side) {
  double sum = 0;
  for (size_t m : side) sum += f.figure(v, m);
  return sum / double(side.size());
}

}  // namespace

bool finding_applies(const PaperFinding& f, const SequenceBootstrap& boot, const FindingSides& sides) {
  return boot.has_all(sides.sensvla, f.ablation) && (!f.against_baseline || boot.has_all(sides.baseline, f.ablation));
}

double finding_difference(const PaperFinding& f, const MetricView& v, const FindingSides& sides) {
  const double ours = side_mean(f, v, sides.sensvla);
  return f.against_baseline ? ours - side_mean(f, v, sides.baseline) : 1.0 - ours;
}

nlohmann::json paper_findings(const std::vector<ModelMetrics>& models, const SequenceBootstrap& boot,
                              const std::vector<size_t>& baselines, const std::vector<size_t>& ours) {
  if (baselines.empty() || baselines.size() != ours.size())
    throw_bad_input("findings: " + std::to_string(baselines.size()) + " baseline and " + std::to_string(ours.size()) +
                    " sensVLA runs, expected the same number (one of each per training seed)");
  const FindingSides sides{baselines, ours};
  const std::string seeds = baselines.size() > 1 ? " (mean of " + std::to_string(baselines.size()) + " training seeds)" : "";
  const std::string level = format_fixed(100 * boot.options().level, 0) + " %";
  nlohmann::json out = nlohmann::json::array();
  for (const PaperFinding& f : paper_finding_definitions()) {
    if (!finding_applies(f, boot, sides)) continue;
    auto side = [&](const std::vector<size_t>& list) {
      return format_interval(boot.interval([&](const MetricView& v) { return side_mean(f, v, list); }), 3);
    };
    const Interval d = boot.interval([&](const MetricView& v) { return finding_difference(f, v, sides); });
    std::string numbers = models[ours[0]].name + " " + f.label + side(ours) + f.unit;
    if (f.against_baseline) {
      numbers += " vs " + models[baselines[0]].name + " " + side(baselines) + f.unit + seeds + "; difference " +
                 format_interval(d, 3) + f.unit + (f.unit.empty() ? "" : " (" + level + " interval)");
    } else {
      numbers += seeds;
    }
    out.push_back(finding(boot, f.claim, d, numbers));
  }
  return out;
}

}  // namespace sensvla::eval

// Evaluation metrics (see metrics.h).
#include "eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "eval/phase.h"

namespace sensvla::eval {

std::string sample_id(const std::string& sequence, int64_t t0_ns) { return sequence + "@" + std::to_string(t0_ns); }


const std::array<const char*, kActionDim> kComponentKeys = {"vx", "steer", "dx", "dy", "arm_rate", "bucket_rate"};

namespace {

constexpr int kDx = 2, kDy = 3;

// Sums of squared errors and path errors of one group.
struct Accumulator {
  std::array<double, kActionDim> se{};
  double se_disp = 0;
  std::array<std::array<double, kActionDim>, kChunk> se_step{};
  std::array<double, kChunk> se_disp_step{};
  double fde = 0, ade = 0;
  int64_t records = 0;

  void add(const PredictionRecord& r) {
    double px = 0, py = 0, tx = 0, ty = 0, path_error = 0;
    for (int k = 0; k < kChunk; ++k) {
      for (int d = 0; d < kActionDim; ++d) {
        const double e = r.predicted[k][d] - r.ground_truth[k][d];
        se[d] += e * e;
        se_step[k][d] += e * e;
      }
      const double ex = r.predicted[k][kDx] - r.ground_truth[k][kDx];
      const double ey = r.predicted[k][kDy] - r.ground_truth[k][kDy];
      se_disp += ex * ex + ey * ey;
      se_disp_step[k] += ex * ex + ey * ey;
      px += r.predicted[k][kDx], py += r.predicted[k][kDy];
      tx += r.ground_truth[k][kDx], ty += r.ground_truth[k][kDy];
      path_error += std::hypot(px - tx, py - ty);
    }
    fde += std::hypot(px - tx, py - ty);
    ade += path_error / kChunk;
    ++records;
  }

  GroupMetrics finish(const ComponentStats& stats) const {
    GroupMetrics g;
    g.samples = records;
    if (records == 0) return g;
    const double n = double(records) * kChunk;
    std::array<double, kActionDim> rmse_z{};
    for (int d = 0; d < kActionDim; ++d) {
      const double rmse = std::sqrt(se[d] / n);
      g.rmse[kComponentKeys[d]] = rmse;
      rmse_z[d] = z_rmse(rmse, stats.std[d]);
    }
    g.agg_z = agg_z(rmse_z);
    g.rmse[kDisplacementKey] = std::sqrt(se_disp / n);
    for (int k = 0; k < kChunk; ++k) {
      std::map<std::string, double> step;
      for (int d = 0; d < kActionDim; ++d) step[kComponentKeys[d]] = std::sqrt(se_step[k][d] / double(records));
      step[kDisplacementKey] = std::sqrt(se_disp_step[k] / double(records));
      g.rmse_per_step.push_back(std::move(step));
    }
    g.fde = fde / double(records);
    g.ade = ade / double(records);
    return g;
  }
};

double z_mse(const PredictionRecord& r, const ComponentStats& stats) {
  double s = 0;
  for (int k = 0; k < kChunk; ++k)
    for (int d = 0; d < kActionDim; ++d) {
      const double e = (r.predicted[k][d] - r.ground_truth[k][d]) / std::max(stats.std[d], kMinStd);
      s += e * e;
    }
  return s;
}

void add_to_sums(const PredictionRecord& r, SequenceSums& s) {
  Accumulator a;
  a.add(r);
  s.task_group = r.task_group;
  ++s.records;
  for (int d = 0; d < kActionDim; ++d) s.se[d] += a.se[d];
  s.se_disp += a.se_disp;
  s.fde += a.fde;
  s.ade += a.ade;
}

std::map<std::string, AblationMetrics> aggregate(const std::vector<const PredictionRecord*>& records,
                                                 const ComponentStats& stats) {
  std::map<std::string, std::map<std::string, Accumulator>> acc;  // ablation -> group
  std::map<std::string, AblationMetrics> out;
  for (const PredictionRecord* r : records) {
    acc[r->ablation]["aggregate"].add(*r);
    acc[r->ablation][r->task_group].add(*r);
    add_to_sums(*r, out[r->ablation].sequences[r->sequence]);
  }
  for (const auto& [ablation, groups] : acc) {
    AblationMetrics& a = out[ablation];
    for (const auto& [group, accumulator] : groups) a.groups[group] = accumulator.finish(stats);
    a.agg_z = a.groups["aggregate"].agg_z;
  }
  auto full = out.find("full");
  for (auto& [name, a] : out) {
    a.delta_x = full != out.end() && full->second.agg_z > 0 ? a.agg_z / full->second.agg_z : 0.0;
  }
  return out;
}

std::map<std::string, std::map<std::string, GroupMetrics>> split_by_phase(
    const std::vector<const PredictionRecord*>& records, const ComponentStats& stats) {
  std::map<std::string, std::map<std::string, Accumulator>> acc;  // ablation -> phase group
  for (const PredictionRecord* r : records) acc[r->ablation][r->phase.empty() ? kUnknownPhase : r->phase].add(*r);
  std::map<std::string, std::map<std::string, GroupMetrics>> out;
  for (const auto& [ablation, phases] : acc)
    for (const auto& [phase, accumulator] : phases) {
      GroupMetrics g = accumulator.finish(stats);
      g.rmse_per_step.clear();
      g.se.assign(accumulator.se.begin(), accumulator.se.end());
      out[ablation][phase] = std::move(g);
    }
  return out;
}

void check_finite(const PredictionRecord& r) {
  for (int k = 0; k < kChunk; ++k)
    for (int d = 0; d < kActionDim; ++d)
      if (!std::isfinite(r.predicted[k][d]) || !std::isfinite(r.ground_truth[k][d]))
        throw_bad_input("sample '" + r.sample + "' (" + r.ablation + "): non-finite action at step " +
                        std::to_string(k) + ", component " + kComponentKeys[d]);
}

}  // namespace

EvalMetrics compute_metrics(const std::vector<PredictionRecord>& records, const ComponentStats& stats) {
  if (stats.size() != kActionDim) throw_bad_input("action statistics must have 6 components");
  EvalMetrics m;
  std::vector<const PredictionRecord*> executed;
  using Key = std::pair<std::string, std::string>;  // (ablation, sample)
  std::map<Key, const PredictionRecord*> best;
  std::map<Key, double> best_score;
  std::map<Key, std::vector<const PredictionRecord*>> draws_of;
  for (const auto& r : records) {
    check_finite(r);
    m.draws = std::max(m.draws, r.draw + 1);
    if (r.draw == 0) executed.push_back(&r);
    const Key key{r.ablation, r.sample};
    draws_of[key].push_back(&r);
    const double score = z_mse(r, stats);
    auto it = best_score.find(key);
    if (it == best_score.end() || score < it->second) {
      best_score[key] = score;
      best[key] = &r;
    }
  }
  for (const auto& [key, list] : draws_of)
    if (std::none_of(list.begin(), list.end(), [](const PredictionRecord* r) { return r->draw == 0; }))
      throw_bad_input("sample '" + key.second + "' (" + key.first + "): no draw 0, the executed draw");
  m.ablations = aggregate(executed, stats);
  m.phases = split_by_phase(executed, stats);
  if (m.draws > 1) {
    std::vector<PredictionRecord> means;  // one record per (ablation, sample): the mean chunk of its draws
    means.reserve(draws_of.size());
    for (const auto& [key, list] : draws_of) {
      PredictionRecord mean = *list.front();
      mean.draw = 0;
      for (auto& row : mean.predicted) row.fill(0.0);
      for (const PredictionRecord* r : list)
        for (int k = 0; k < kChunk; ++k)
          for (int d = 0; d < kActionDim; ++d) mean.predicted[k][d] += r->predicted[k][d] / double(list.size());
      means.push_back(std::move(mean));
    }
    std::vector<const PredictionRecord*> mean_refs, chosen;
    for (const auto& r : means) mean_refs.push_back(&r);
    for (const auto& [key, r] : best) chosen.push_back(r);
    m.draw_mean = aggregate(mean_refs, stats);
    m.best_of_k = aggregate(chosen, stats);
  }
  return m;
}

namespace {

nlohmann::json group_to_json(const GroupMetrics& g) {
  return {{"rmse", g.rmse}, {"rmse_per_step", g.rmse_per_step}, {"fde", g.fde},
          {"ade", g.ade},   {"agg_z", g.agg_z},                 {"samples", g.samples}};
}

nlohmann::json sums_to_json(const SequenceSums& s) {
  return {{"task_group", s.task_group}, {"records", s.records}, {"se", s.se},
          {"se_disp", s.se_disp},       {"fde_sum", s.fde},     {"ade_sum", s.ade}};
}

nlohmann::json ablations_to_json(const std::map<std::string, AblationMetrics>& ablations) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [name, a] : ablations) {
    nlohmann::json groups = nlohmann::json::object(), sequences = nlohmann::json::object();
    for (const auto& [g, metrics] : a.groups) groups[g] = group_to_json(metrics);
    for (const auto& [seq, sums] : a.sequences) sequences[seq] = sums_to_json(sums);
    out[name] = {{"groups", groups}, {"agg_z", a.agg_z}, {"delta_x", a.delta_x}, {"per_sequence", sequences}};
  }
  return out;
}

double number_field(const nlohmann::json& j, const char* key, const std::string& where) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_number()) throw_bad_input(where + ": missing number '" + key + "'");
  return it->get<double>();
}

nlohmann::json chunk_to_json(const Chunk& c) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : c) rows.push_back(row);
  return rows;
}

Chunk chunk_from_json(const nlohmann::json& j, const std::string& where) {
  Chunk c{};
  if (!j.is_array() || j.size() != kChunk) throw_bad_input(where + ": expected a 10 x 6 array");
  for (int k = 0; k < kChunk; ++k) {
    if (!j[k].is_array() || j[k].size() != kActionDim)
      throw_bad_input(where + "[" + std::to_string(k) + "]: expected 6 numbers");
    for (int d = 0; d < kActionDim; ++d) {
      if (!j[k][d].is_number()) throw_bad_input(where + "[" + std::to_string(k) + "][" + std::to_string(d) + "]: expected a number");
      c[k][d] = j[k][d].get<double>();
    }
  }
  return c;
}

std::string string_field(const nlohmann::json& j, const char* key, const std::string& where) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_string()) throw_bad_input(where + ": missing string field '" + key + "'");
  return it->get<std::string>();
}

}  // namespace

nlohmann::json metrics_to_json(const EvalMetrics& m) {
  nlohmann::json j = {{"ablations", ablations_to_json(m.ablations)}, {"draws", m.draws},
                      {"headline", "draw 0 (the executed draw)"}};
  if (!m.draw_mean.empty()) j["draw_mean"] = ablations_to_json(m.draw_mean);
  if (!m.best_of_k.empty()) j["best_of_k"] = ablations_to_json(m.best_of_k);
  nlohmann::json phases = nlohmann::json::object();
  for (const auto& [ablation, groups] : m.phases)
    for (const auto& [phase, g] : groups) {
      nlohmann::json p = group_to_json(g);
      p.erase("rmse_per_step");
      p["se"] = g.se;
      phases[ablation][phase] = std::move(p);
    }
  j["diagnostics"]["phases"] = std::move(phases);
  return j;
}

std::map<std::string, SequenceSums> sequence_sums_from_json(const nlohmann::json& per_sequence, const std::string& where) {
  if (!per_sequence.is_object()) throw_bad_input(where + ": expected an object of per-sequence sums");
  std::map<std::string, SequenceSums> out;
  for (const auto& [name, j] : per_sequence.items()) {
    const std::string at = where + "." + name;
    SequenceSums s;
    s.task_group = string_field(j, "task_group", at);
    s.records = static_cast<int64_t>(number_field(j, "records", at));
    if (!j.contains("se") || !j["se"].is_array() || j["se"].size() != kActionDim)
      throw_bad_input(at + ": 'se' must be 6 numbers");
    for (int d = 0; d < kActionDim; ++d) s.se[d] = j["se"][d].get<double>();
    s.se_disp = number_field(j, "se_disp", at);
    s.fde = number_field(j, "fde_sum", at);
    s.ade = number_field(j, "ade_sum", at);
    if (s.records <= 0) throw_bad_input(at + ": 'records' must be positive");
    out[name] = s;
  }
  return out;
}

nlohmann::json record_to_json(const PredictionRecord& r) {
  return {{"sample", r.sample},       {"sequence", r.sequence},
          {"task_group", r.task_group}, {"ablation", r.ablation},
          {"draw", r.draw},           {"phase", r.phase},
          {"predicted", chunk_to_json(r.predicted)},
          {"ground_truth", chunk_to_json(r.ground_truth)}};
}

PredictionRecord record_from_json(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw_bad_input(where + ": expected a JSON object");
  PredictionRecord r;
  r.sample = string_field(j, "sample", where);
  r.sequence = string_field(j, "sequence", where);
  r.task_group = string_field(j, "task_group", where);
  r.ablation = string_field(j, "ablation", where);
  if (j.contains("draw")) {
    if (!j["draw"].is_number_integer() || j["draw"].get<int>() < 0) throw_bad_input(where + ": 'draw' must be >= 0");
    r.draw = j["draw"].get<int>();
  }
  if (j.contains("phase")) r.phase = string_field(j, "phase", where);
  if (!j.contains("predicted") || !j.contains("ground_truth"))
    throw_bad_input(where + ": missing 'predicted' or 'ground_truth'");
  r.predicted = chunk_from_json(j["predicted"], where + ": predicted");
  r.ground_truth = chunk_from_json(j["ground_truth"], where + ": ground_truth");
  return r;
}

std::vector<PredictionRecord> read_predictions(const std::string& path) {
  std::istringstream in(read_file(path));
  std::vector<PredictionRecord> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    const std::string where = path + ":" + std::to_string(n);
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded()) throw_bad_input(where + ": not valid JSON");
    out.push_back(record_from_json(j, where));
  }
  return out;
}

}  // namespace sensvla::eval

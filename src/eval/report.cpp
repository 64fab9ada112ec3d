// Markdown and CSV tables of evaluation metrics (see report.h).
#include "eval/report.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/format.h"
#include "eval/bootstrap.h"
#include "eval/diagnostics.h"
#include "eval/metrics.h"
#include "eval/seeds.h"

namespace sensvla::eval {
namespace {

const char* const kPaperAblations[] = {"full", "img-blur", "no-state-hist", "no-bev", "no-cam"};
const char* const kGroups[] = {"aggregate", "loading", "driving"};

// j[keys[0]][keys[1]]... with an error naming the file and path.
const nlohmann::json& at(const ModelMetrics& m, std::initializer_list<std::string> keys) {
  const nlohmann::json* j = m.metrics;
  std::string path;
  for (const auto& k : keys) {
    path += (path.empty() ? "" : ".") + k;
    if (!j->is_object() || !j->contains(k)) throw_bad_input(m.source + ": missing key '" + path + "'");
    j = &(*j)[k];
  }
  return *j;
}

double number(const ModelMetrics& m, std::initializer_list<std::string> keys) {
  const auto& j = at(m, keys);
  if (!j.is_number()) throw_bad_input(m.source + ": expected a number at '" + *(keys.end() - 1) + "'");
  return j.get<double>();
}

bool has_group(const ModelMetrics& m, const std::string& ablation, const std::string& group) {
  const auto& a = at(m, {"ablations"});
  return a.contains(ablation) && a[ablation].contains("groups") && a[ablation]["groups"].contains(group);
}

std::vector<std::string> table1_columns() {
  std::vector<std::string> c(kComponentKeys.begin(), kComponentKeys.end());
  c.push_back(kDisplacementKey);
  return c;
}

}  // namespace

std::string relative_change(double value, double reference) {
  if (reference == 0 || !std::isfinite(reference)) return "n/a";
  return format_number("%+.1f %%", 100.0 * (value - reference) / reference);
}

std::vector<std::string> ablation_order(const nlohmann::json& metrics) {
  std::vector<std::string> out;
  if (!metrics.contains("ablations")) return out;
  const auto& a = metrics["ablations"];
  for (const char* name : kPaperAblations)
    if (a.contains(name)) out.push_back(name);
  for (const auto& [name, value] : a.items())
    if (std::find(out.begin(), out.end(), name) == out.end()) out.push_back(name);
  return out;
}

std::string table1_markdown(const std::vector<ModelMetrics>& models, const std::string& ablation) {
  std::ostringstream s;
  const auto columns = table1_columns();
  s << "| group | model |";
  for (const auto& c : columns) s << " " << c << " |";
  s << " FDE | ADE | samples |\n|---|---|";
  for (size_t i = 0; i < columns.size() + 3; ++i) s << "---:|";
  s << "\n";
  for (const char* group : kGroups) {
    if (models.empty() || !has_group(models[0], ablation, group)) continue;
    for (size_t mi = 0; mi < models.size(); ++mi) {
      const auto& m = models[mi];
      if (!has_group(m, ablation, group)) continue;
      s << "| " << group << " | " << m.name << " |";
      for (const auto& c : columns) s << " " << format_fixed(number(m, {"ablations", ablation, "groups", group, "rmse", c}), 3) << " |";
      s << " " << format_fixed(number(m, {"ablations", ablation, "groups", group, "fde"}), 3) << " | "
        << format_fixed(number(m, {"ablations", ablation, "groups", group, "ade"}), 3) << " | "
        << int64_t(number(m, {"ablations", ablation, "groups", group, "samples"})) << " |\n";
      if (mi == 0) continue;
      // Relative change of this model against the first.
      const auto& r = models[0];
      s << "| " << group << " | Δ vs " << r.name << " |";
      for (const auto& c : columns)
        s << " " << relative_change(number(m, {"ablations", ablation, "groups", group, "rmse", c}),
                                    number(r, {"ablations", ablation, "groups", group, "rmse", c}))
          << " |";
      for (const char* k : {"fde", "ade"})
        s << " " << relative_change(number(m, {"ablations", ablation, "groups", group, k}),
                                    number(r, {"ablations", ablation, "groups", group, k}))
          << " |";
      s << " |\n";
    }
  }
  return s.str();
}

std::string table2_markdown(const std::vector<ModelMetrics>& models) {
  std::ostringstream s;
  s << "| ablation |";
  for (const auto& m : models) s << " " << m.name << " Agg | " << m.name << " Δ× |";
  s << "\n|---|";
  for (size_t i = 0; i < models.size(); ++i) s << "---:|---:|";
  s << "\n";
  if (models.empty()) return s.str();
  // Every ablation any model has, in the paper's order (the baseline has no no-bev).
  nlohmann::json all = {{"ablations", nlohmann::json::object()}};
  for (const auto& m : models)
    for (const auto& name : ablation_order(*m.metrics)) all["ablations"][name] = true;
  for (const auto& ablation : ablation_order(all)) {
    s << "| " << ablation << " |";
    for (const auto& m : models) {
      if (!at(m, {"ablations"}).contains(ablation)) {
        s << " – | – |";
        continue;
      }
      s << " " << format_fixed(number(m, {"ablations", ablation, "agg_z"}), 3) << " | "
        << format_fixed(number(m, {"ablations", ablation, "delta_x"}), 2) << " |";
    }
    s << "\n";
  }
  return s.str();
}

std::string per_step_markdown(const ModelMetrics& m, const std::string& ablation) {
  std::ostringstream s;
  const auto columns = table1_columns();
  s << "| step | t (s) |";
  for (const auto& c : columns) s << " " << c << " |";
  s << "\n|---:|---:|";
  for (size_t i = 0; i < columns.size(); ++i) s << "---:|";
  s << "\n";
  const auto& steps = at(m, {"ablations", ablation, "groups", "aggregate", "rmse_per_step"});
  for (size_t k = 0; k < steps.size(); ++k) {
    s << "| " << k << " | " << format_fixed(0.2 * double(k + 1), 1) << " |";
    for (const auto& c : columns) s << " " << format_fixed(steps[k].at(c).get<double>(), 3) << " |";
    s << "\n";
  }
  return s.str();
}

std::string table1_csv(const ModelMetrics& m) {
  std::ostringstream s;
  s << "ablation,group,metric,value\n";
  for (const auto& ablation : ablation_order(*m.metrics))
    for (const auto& [group, g] : at(m, {"ablations", ablation, "groups"}).items()) {
      for (const auto& c : table1_columns())
        s << ablation << "," << group << ",rmse_" << c << "," << g.at("rmse").at(c).get<double>() << "\n";
      s << ablation << "," << group << ",fde," << g.at("fde").get<double>() << "\n";
      s << ablation << "," << group << ",ade," << g.at("ade").get<double>() << "\n";
      s << ablation << "," << group << ",samples," << g.at("samples").get<int64_t>() << "\n";
    }
  return s.str();
}

std::string table2_csv(const ModelMetrics& m) {
  std::ostringstream s;
  s << "ablation,agg_z,delta_x\n";
  for (const auto& ablation : ablation_order(*m.metrics))
    s << ablation << "," << number(m, {"ablations", ablation, "agg_z"}) << ","
      << number(m, {"ablations", ablation, "delta_x"}) << "\n";
  return s.str();
}

std::string per_step_csv(const ModelMetrics& m) {
  std::ostringstream s;
  s << "ablation,group,step,component,rmse\n";
  for (const auto& ablation : ablation_order(*m.metrics))
    for (const auto& [group, g] : at(m, {"ablations", ablation, "groups"}).items()) {
      const auto& steps = g.at("rmse_per_step");
      for (size_t k = 0; k < steps.size(); ++k)
        for (const auto& c : table1_columns())
          s << ablation << "," << group << "," << k << "," << c << "," << steps[k].at(c).get<double>() << "\n";
    }
  return s.str();
}

namespace {

std::string discard_table(const nlohmann::json& discarded) {
  std::ostringstream s;
  s << "| reason | ticks |\n|---|---:|\n";
  for (const auto& [reason, n] : discarded.items()) s << "| " << reason << " | " << n.get<int64_t>() << " |\n";
  return s.str();
}

// A figure that may be null (no validation ran): the number or "n/a".
std::string optional_figure(const nlohmann::json& v, int decimals = 3) {
  return v.is_number() ? format_fixed(v.get<double>(), decimals) : "n/a";
}

void demo_introduction(const ModelMetrics& d, std::ostringstream& md) {
  const std::string scale = at(d, {"scale"}).get<std::string>();
  md << "# sensVLA demo report (scale " << scale << ")\n\n"
     << "Date " << at(d, {"date"}).get<std::string>() << "; machine: "
     << at(d, {"machine", "description"}).get<std::string>() << ". Config `" << at(d, {"config"}).get<std::string>()
     << "`, seed " << at(d, {"seed"}).get<uint64_t>() << ".\n\n"
     << "Everything here is produced by `sensvla demo --scale " << scale
     << "` from nothing but the simulator: the data are simulated, the Qwen3-VL base is a *random* tiny "
        "checkpoint (no pretrained weights can be downloaded on this machine; the tokenizer is the real Qwen3 one)"
     << (d.metrics->contains("vision") ? " whose vision tower is then pretrained here on the simulator's camera labels "
                                          "(class and depth per pixel) and frozen, as the paper freezes Qwen3-VL's"
                                        : "")
     << ", "
        "the PointPillars encoder is pretrained here on the simulator's ground-truth BEV maps, and both policies are "
        "trained with the `tiny` config. The numbers show the pipeline working and the effect of the lidar pathway "
        "on this data; they are not the paper's model.\n\n";
  const bool seeds = d.metrics->contains("seeds");
  const size_t seed_count = seeds ? at(d, {"seeds", "seeds"}).size() : 1;
  md << "## Findings of the paper, checked on this run\n\n";
  if (seeds)
    md << "Each model is trained with " << seed_count << " seeds; a finding is decided on the mean of the "
       << seed_count << " models of each kind (section *Across training seeds* gives the spread between seeds).\n\n";
  int n = 1;
  for (const auto& f : at(d, {"findings"})) {
    md << n++ << ". " << f.at("claim").get<std::string>() << ": **" << f.at("verdict").get<std::string>() << "** — "
       << f.at("numbers").get<std::string>() << ".\n";
  }
  md << "\nA finding holds when the whole 95 % interval of the difference it rests on lies on its side, does not "
        "hold when it lies wholly on the other, and is not distinguishable otherwise. Intervals: percentile "
        "bootstrap over the test sequences (2,000 resamples within each task group, both models resampled "
        "together).\n";
}

// Mean ± interval across training seeds (eval/seeds.h), when there are several.
void demo_seeds(const ModelMetrics& d, std::ostringstream& md) {
  if (!d.metrics->contains("seeds") || !at(d, {"seeds"}).contains("summary")) return;
  const auto& seeds = at(d, {"seeds"});
  const auto& summary = seeds.at("summary");
  md << "## Across training seeds\n\n"
     << "Every model retrained with seeds " << seed_list_text(summary.at("seeds").get<std::vector<uint64_t>>())
     << " (same data, schedule and evaluation noise; the tables above are seed "
     << at(d, {"seed"}).get<uint64_t>() << "'s). Each figure is computed on every test sequence once per seed; "
        "± is the half-width of the 95 % Student-t interval of the mean over seeds, mean ± t·s/√n.\n\n"
     << seed_summary_markdown(summary) << "\n";
  if (seeds.contains("first_seed_findings")) {
    md << "Decided on the first seed's models alone (sequence bootstrap):";
    int n = 1;
    for (const auto& f : seeds.at("first_seed_findings")) {
      md << (n > 1 ? ";" : "") << " " << n << ". **" << f.at("verdict").get<std::string>() << "**";
      ++n;
    }
    md << ".\n\n";
  }
}

void demo_tables(const ModelMetrics& d, std::ostringstream& md) {
  const std::vector<ModelMetrics> models = {{"baseline", "eval/baseline/metrics.json", &at(d, {"eval", "baseline"})},
                                            {"sensvla", "eval/sensvla/metrics.json", &at(d, {"eval", "sensvla"})}};
  const auto& ours = models[1];
  const bool intervals = has_sequence_sums(models);
  std::unique_ptr<SequenceBootstrap> boot;
  if (intervals) boot = std::make_unique<SequenceBootstrap>(models);
  md << "\n## Table I — physical RMSE by task group (full inputs; relative change of sensVLA vs the baseline)\n\n"
     << (intervals ? table1_interval_markdown(models, *boot) : table1_markdown(models)) << "\n"
     << "Units: vx m/s, steer rad, dx/dy/dx+dy/FDE/ADE m, arm_rate/bucket_rate rad/s. Test split: "
     << at(ours, {"scored_sequences"}).size() << " sequences, " << at(ours, {"samples"}).get<int64_t>()
     << " samples (every " << at(ours, {"stride"}).get<int64_t>() << "-th of "
     << at(ours, {"split_samples"}).get<int64_t>() << "), noise seed " << at(ours, {"seed"}).get<int64_t>() << ", "
     << at(ours, {"draws"}).get<int>() << " draw(s) per sample; the figures score draw 0, the chunk the controller "
     << "executes. Brackets: 95 % interval from resampling the test sequences.\n\n"
     << "## Table II — robustness ablations (Agg = mean z-space RMSE; Δ× = Agg / Agg(full))\n\n"
     << (intervals ? table2_interval_markdown(models, *boot) : table2_markdown(models)) << "\n"
     << "The baseline has no BEV pathway, so it has no no-bev row. img-blur: Gaussian sigma "
     << format_fixed(number(ours, {"blur_sigma"}), 1) << " px.\n\n";
}

// The closed-loop stage (`sensvla drive` per model, scenario and fault).
void demo_closed_loop(const ModelMetrics& d, std::ostringstream& md) {
  if (!d.metrics->contains("closed_loop")) return;
  const auto& c = at(d, {"closed_loop"});
  md << "## Closed loop — the models in control of the simulated machine\n\n"
     << c.at("episodes").get<int>() << " episode(s) of " << format_fixed(c.at("duration_s").get<double>(), 0)
     << " s per row (seeds after the training sequences'), executor " << c.at("executor").get<std::string>()
     << ", latency " << c.at("latency").get<std::string>()
     << "; a camera blackout turns both cameras black from halfway to the end. Success: loading, a fill then a dump "
        "into the truck without collision; driving, the tunnel's end without collision (docs/closed_loop.md).\n\n"
     << "| model | scenario | faults | success | cycles | tunnel progress (m) | collisions | safety stops | nominal share "
        "| max chunk jump (m) | report |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& r : c.at("runs")) {
    const auto& s = r.at("summary");
    md << "| " << r.at("model").get<std::string>() << " | " << r.at("scenario").get<std::string>() << " | "
       << r.at("faults").get<std::string>() << " | " << format_fixed(100 * s.at("success_rate").get<double>(), 0) << " % | "
       << format_fixed(s.at("cycles_mean").get<double>(), 2) << " | "
       << format_fixed(s.at("tunnel_progress_m_mean").get<double>(), 1) << " | "
       << format_fixed(s.at("collisions_mean").get<double>(), 2) << " | "
       << format_fixed(s.at("safety_stops_mean").get<double>(), 2) << " | "
       << format_fixed(100 * s.at("nominal_share").get<double>(), 0) << " % | "
       << format_fixed(s.at("max_chunk_jump_mean").get<double>(), 3) << " | [report](" << r.at("report").get<std::string>()
       << ") |\n";
  }
  md << "\n";
}

void demo_pictures(const ModelMetrics& d, std::ostringstream& md) {
  md << "## Pictures\n\n";
  for (const auto& p : at(d, {"pictures"})) {
    md << "**" << p.at("model").get<std::string>() << ", " << p.at("group").get<std::string>() << "** ("
       << (p.at("kind") == "sample" ? "sample " + p.at("sample").get<std::string>() +
                                          ": BEV of the fused cloud, ground-truth 2 s path green, prediction red, "
                                          "front and rear views"
                                    : "sequence " + p.at("sequence").get<std::string>() +
                                          ": first predicted step vs truth over the sequence")
       << ")\n\n![](" << p.at("file").get<std::string>() << ")\n\n";
  }
  md << "Training curves: [baseline](train/baseline/loss.png), [sensVLA](train/sensvla/loss.png).\n\n";
}

void demo_data(const ModelMetrics& d, std::ostringstream& md) {
  const auto& data = at(d, {"data"});
  const auto& scale = at(d, {"scale_settings"});
  md << "## Data\n\n"
     << data.at("sequences").get<int64_t>() << " sequences (" << scale.at("loading_sequences").get<int>() << " loading, "
     << scale.at("driving_sequences").get<int>() << " driving, " << format_fixed(scale.at("duration_s").get<double>(), 0)
     << " s each), split by sequence into " << data.at("sequences_by_split").at("train").get<int64_t>()
     << " training, " << data.at("sequences_by_split").at("val").get<int64_t>() << " validation ("
     << scale.at("val_per_group").get<int>() << " of each group: checkpoint selection) and "
     << data.at("sequences_by_split").at("test").get<int64_t>() << " test sequences ("
     << scale.at("test_per_group").get<int>() << " of each group: every figure of this report); "
     << data.at("ticks").get<int64_t>() << " command ticks, " << data.at("samples").at("train").get<int64_t>()
     << " training, " << data.at("samples").at("val").get<int64_t>() << " validation and "
     << data.at("samples").at("test").get<int64_t>() << " test samples.\n\nDiscard report (ticks not used as samples, by the first reason that applies):\n\n"
     << discard_table(data.at("discarded")) << "\n";
  if (!data.at("problems").empty()) {
    md << "Problems found while reading:\n\n";
    for (const auto& p : data.at("problems")) md << "- " << p.get<std::string>() << "\n";
    md << "\n";
  }
}

void demo_training(const ModelMetrics& d, std::ostringstream& md) {
  const auto& bev = at(d, {"bev"});
  md << "## BEV pretraining\n\n"
     << bev.at("steps").get<int64_t>() << " steps; validation occupancy IoU "
     << optional_figure(bev.at("val").at("occupancy_iou")) << ", mean class IoU "
     << optional_figure(bev.at("val").at("mean_iou")) << ".\n\n";
  if (d.metrics->contains("vision")) {
    const auto& v = at(d, {"vision"});
    md << "## Vision-tower pretraining\n\n"
       << v.at("steps").get<int64_t>() << " steps on the camera labels (`sensvla pretrain-vision`, docs/vlm.md); "
       << "validation token mIoU " << optional_figure(v.at("val_before").at("mean_iou")) << " before, "
       << optional_figure(v.at("val").at("mean_iou")) << " after; depth MAE "
       << optional_figure(v.at("val_before").at("depth_mae_m")) << " m before, "
       << optional_figure(v.at("val").at("depth_mae_m")) << " m after.\n\n";
  }
  md << "## Training\n\n| model | seed | steps | LoRA trained in steps | final loss | best validation Agg | samples/s | seconds |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|\n";
  // The first seed's runs (demo.json "train"), then the other seeds' ("seeds"/"train"/SEED).
  struct Run {
    std::string model, seed;
    const nlohmann::json* summary;
  };
  std::vector<Run> runs;
  for (const char* model : {"baseline", "sensvla"}) {
    runs.push_back({model, std::to_string(at(d, {"seed"}).get<uint64_t>()), &at(d, {"train", model})});
    if (d.metrics->contains("seeds"))
      for (const auto& [seed, models] : at(d, {"seeds", "train"}).items())
        if (models.contains(model)) runs.push_back({model, seed, &models.at(model)});
  }
  for (const Run& run : runs) {
    const auto& t = *run.summary;
    const auto& lora = t.at("lora");
    const std::string lora_steps = lora.at("first_trained_step").is_null()
                                       ? std::string("none")
                                       : std::to_string(lora.at("first_trained_step").get<int64_t>()) + "–" +
                                             std::to_string(lora.at("total_steps").get<int64_t>());
    md << "| " << run.model << " | " << run.seed << " | " << t.at("steps").get<int64_t>() << " | " << lora_steps << " | "
       << format_fixed(t.at("final_loss").get<double>(), 3)
       << " | " << optional_figure(t.at("best_val_agg_z")) << " | " << format_fixed(t.at("samples_per_s").get<double>(), 1)
       << " | " << format_fixed(t.at("seconds").get<double>(), 0) << " |\n";
  }
  md << "\nLoRA is frozen for the first `train.lora_freeze_share` of the optimizer steps (the paper's 1 epoch of "
        "30) and trains in the rest; `best/` is the checkpoint with the lowest validation Agg.\n";
}

void demo_stage_times(const ModelMetrics& d, std::ostringstream& md) {
  md << "\n## Time per stage\n\n| stage | seconds |\n|---|---:|\n";
  double total = 0;
  for (const auto& s : at(d, {"stages"})) {
    md << "| " << s.at("name").get<std::string>() << " | " << format_fixed(s.at("seconds").get<double>(), 0) << " |\n";
    total += s.at("seconds").get<double>();
  }
  md << "| total (before the report) | " << format_fixed(total, 0) << " |\n\n"
     << "Each model's evaluation (metrics.json, report.md, CSVs, predictions.jsonl) is under `eval/<model>/`; "
        "`sensvla compare eval/baseline eval/sensvla` rebuilds the tables from those files.\n";
}

}  // namespace

std::string demo_report_markdown(const nlohmann::json& demo, const std::string& source) {
  const ModelMetrics d{"demo", source, &demo};
  std::ostringstream md;
  demo_introduction(d, md);
  demo_tables(d, md);
  demo_seeds(d, md);
  md << diagnostics_markdown({{"baseline", "eval/baseline/metrics.json", &at(d, {"eval", "baseline"})},
                              {"sensvla", "eval/sensvla/metrics.json", &at(d, {"eval", "sensvla"})}});
  demo_closed_loop(d, md);
  demo_pictures(d, md);
  demo_data(d, md);
  demo_training(d, md);
  demo_stage_times(d, md);
  return md.str();
}

}  // namespace sensvla::eval

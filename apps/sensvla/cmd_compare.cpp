// `sensvla compare EVAL_DIR... [--resamples N] [--seed S] [--json]`: the
// paper's two tables side by side for several evaluated models (each
// EVAL_DIR holds the metrics.json that `sensvla eval` wrote), every figure
// and every difference with its 95 % interval from resampling the test
// sequences (eval/bootstrap.h). The first directory is the reference for
// relative changes ("-28.1 %" v_x RMSE), so list the baseline first; with a
// baseline and a sensvla model the paper's findings follow, each as
// "holds", "does not hold" or "not distinguishable at 95 %".
#include <cstdio>
#include <filesystem>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "eval/bootstrap.h"
#include "eval/report.h"

namespace sensvla::cli {
namespace {

struct CompareArgs {
  std::vector<std::string> dirs;
  std::string ablation = "full";
  eval::BootstrapOptions bootstrap;
  bool json = false;
};

nlohmann::json load_metrics(const std::string& path) {
  nlohmann::json j = nlohmann::json::parse(read_file(path), nullptr, false);
  if (j.is_discarded()) throw_bad_input(path + ": not valid JSON");
  if (!j.is_object() || !j.contains("ablations") || !j["ablations"].is_object())
    throw_bad_input(path + ": expected a metrics.json document with an 'ablations' object");
  return j;
}

// Label: the "model" field `sensvla eval` records, else the directory name.
std::string model_name(const nlohmann::json& metrics, const std::string& dir) {
  if (metrics.contains("model") && metrics["model"].is_string()) return metrics["model"].get<std::string>();
  return std::filesystem::path(dir).lexically_normal().filename().string();
}

void compare(const CompareArgs& args) {
  std::vector<std::unique_ptr<nlohmann::json>> documents;
  std::vector<eval::ModelMetrics> models;
  for (const auto& dir : args.dirs) {
    const std::string path = std::filesystem::is_directory(dir) ? dir + "/metrics.json" : dir;
    documents.push_back(std::make_unique<nlohmann::json>(load_metrics(path)));
    models.push_back({model_name(*documents.back(), dir), path, documents.back().get()});
  }
  const bool intervals = eval::has_sequence_sums(models);
  std::unique_ptr<eval::SequenceBootstrap> boot;
  if (intervals) boot = std::make_unique<eval::SequenceBootstrap>(models, args.bootstrap);
  const std::string table1 =
      intervals ? eval::table1_interval_markdown(models, *boot, args.ablation) : eval::table1_markdown(models, args.ablation);
  const std::string table2 = intervals ? eval::table2_interval_markdown(models, *boot) : eval::table2_markdown(models);
  nlohmann::json findings = nlohmann::json::array();
  size_t base = models.size(), ours = models.size();
  for (size_t i = 0; i < models.size(); ++i) {
    if (models[i].name == "baseline" && base == models.size()) base = i;
    if (models[i].name == "sensvla" && ours == models.size()) ours = i;
  }
  if (intervals && base < models.size() && ours < models.size()) findings = eval::paper_findings(models, *boot, base, ours);
  const std::string note = intervals ? "every figure with its " + std::to_string(int(100 * args.bootstrap.level + 0.5)) +
                                           " % interval from " + std::to_string(args.bootstrap.resamples) +
                                           " resamples of the " + std::to_string(boot->sequences()) +
                                           " scored sequences (stratified by task group)"
                                     : "no intervals: a metrics.json lacks per-sequence sums (rerun `sensvla eval`)";
  if (args.json) {
    nlohmann::json out = {{"reference", models[0].name}, {"table1_markdown", table1}, {"table2_markdown", table2},
                          {"intervals", note}, {"findings", findings}};
    nlohmann::json per_model = nlohmann::json::object();
    for (const auto& m : models) per_model[m.name] = *m.metrics;
    out["models"] = per_model;
    std::printf("%s\n", out.dump(2).c_str());
    return;
  }
  std::printf("Intervals: %s.\n\n", note.c_str());
  std::printf("## Table I: RMSE (physical units), ablation '%s'\n\n%s\n", args.ablation.c_str(), table1.c_str());
  std::printf("## Table II: robustness (Agg = mean z-space RMSE; Δ× = Agg / Agg(full))\n\n%s", table2.c_str());
  if (!findings.empty()) {
    std::printf("\n## Findings of the paper\n\n");
    int n = 1;
    for (const auto& f : findings)
      std::printf("%d. %s: **%s**: %s.\n", n++, f["claim"].get<std::string>().c_str(),
                  f["verdict"].get<std::string>().c_str(), f["numbers"].get<std::string>().c_str());
  }
}

void setup(CLI::App& root) {
  auto args = std::make_shared<CompareArgs>();
  auto* cmd = root.add_subcommand("compare", "Tables I and II side by side for several evaluated models");
  cmd->add_option("EVAL_DIR", args->dirs, "directories written by `sensvla eval` (or metrics.json files); the first is the reference")
      ->required()
      ->check(CLI::ExistingPath);
  cmd->add_option("--ablation", args->ablation, "ablation shown in Table I (default: full)");
  cmd->add_option("--resamples", args->bootstrap.resamples, "bootstrap resamples of the test sequences (default 2000)");
  cmd->add_option("--seed", args->bootstrap.seed, "bootstrap seed (default 0)");
  cmd->add_flag("--json", args->json, "print one JSON document on stdout");
  cmd->callback([args] { compare(*args); });
}

SENSVLA_COMMAND("compare", setup);

}  // namespace
}  // namespace sensvla::cli

// `sensvla compare EVAL_DIR... [--json]`: the paper's two tables side by side
// for several evaluated models (each EVAL_DIR holds the metrics.json that
// `sensvla eval` wrote). The first directory is the reference for relative
// changes ("-28.1 %" v_x RMSE), so list the baseline first.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "eval/report.h"

namespace sensvla::cli {
namespace {

struct CompareArgs {
  std::vector<std::string> dirs;
  std::string ablation = "full";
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
  const std::string table1 = eval::table1_markdown(models, args.ablation);
  const std::string table2 = eval::table2_markdown(models);
  if (args.json) {
    nlohmann::json out = {{"reference", models[0].name}, {"table1_markdown", table1}, {"table2_markdown", table2}};
    nlohmann::json per_model = nlohmann::json::object();
    for (const auto& m : models) per_model[m.name] = *m.metrics;
    out["models"] = per_model;
    std::printf("%s\n", out.dump(2).c_str());
    return;
  }
  std::printf("## Table I: per-step RMSE (physical units), ablation '%s'\n\n%s\n", args.ablation.c_str(),
              table1.c_str());
  std::printf("## Table II: robustness (Agg = mean z-space RMSE; Δ× = Agg / Agg(full))\n\n%s", table2.c_str());
}

void setup(CLI::App& root) {
  auto args = std::make_shared<CompareArgs>();
  auto* cmd = root.add_subcommand("compare", "Tables I and II side by side for several evaluated models");
  cmd->add_option("EVAL_DIR", args->dirs, "directories written by `sensvla eval` (or metrics.json files); the first is the reference")
      ->required()
      ->check(CLI::ExistingPath);
  cmd->add_option("--ablation", args->ablation, "ablation shown in Table I (default: full)");
  cmd->add_flag("--json", args->json, "print one JSON document on stdout");
  cmd->callback([args] { compare(*args); });
}

SENSVLA_COMMAND("compare", setup);

}  // namespace
}  // namespace sensvla::cli

// `sensvla index --data DIR [--json]`: indexes a dataset directory (one
// .mcap per sequence) into samples under the sync rules of SPEC §3 and
// reports the sequences, kept samples per split and task group, discards
// per reason, the damage found, and the normalisation statistics of the
// training split (optionally saved with --stats-out). The index is cached
// in DIR/index/ and rebuilt only for recordings that changed.
#include <cstdio>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/config.h"
#include "core/error.h"
#include "core/norm_stats.h"
#include "data/dataset.h"

namespace sensvla::cli {
namespace {

struct Args {
  std::string dir, config, task_groups, split, stats_out;
  bool json = false, no_cache = false;
  int threads = 2;
};

void print_human(const nlohmann::json& r) {
  const auto count = [](const nlohmann::json& j, const char* key) { return static_cast<long long>(j[key].get<int64_t>()); };
  const auto& seqs = r["sequences_by_split"];
  std::printf("%d sequences (%lld train / %lld val / %lld test), %lld ticks: %lld train / %lld val / %lld test samples\n",
              r["sequences"].get<int>(), count(seqs, "train"), count(seqs, "val"), count(seqs, "test"),
              count(r, "ticks"), count(r["samples"], "train"), count(r["samples"], "val"), count(r["samples"], "test"));
  for (const auto& [group, n] : r["by_task_group"].items())
    std::printf("  task group %-10s train %6lld  val %6lld  test %6lld\n", group.c_str(), count(n, "train"),
                count(n, "val"), count(n, "test"));
  std::printf("  discarded:");
  for (const auto& [reason, n] : r["discarded"].items())
    std::printf(" %s %lld", reason.c_str(), static_cast<long long>(n.get<int64_t>()));
  std::printf("\n  index cache: %d reused, %d rebuilt\n", r["cache"]["hits"].get<int>(), r["cache"]["rebuilt"].get<int>());
  for (const auto& p : r["problems"]) std::printf("  problem: %s\n", p.get<std::string>().c_str());
  if (r["norm_stats"].is_null()) {
    std::printf("  normalisation statistics: none (%s)\n", r["norm_stats_error"].get<std::string>().c_str());
    return;
  }
  const auto& s = r["norm_stats"];
  for (const char* part : {"state", "action"}) {
    std::printf("  %s statistics over %lld vectors:\n", part, static_cast<long long>(s[part]["count"].get<int64_t>()));
    for (size_t i = 0; i < s[part]["names"].size(); ++i)
      std::printf("    %-14s mean %10.4f  std %9.4f  q01 %10.4f  q99 %10.4f\n",
                  s[part]["names"][i].get<std::string>().c_str(), s[part]["mean"][i].get<double>(),
                  s[part]["std"][i].get<double>(), s[part]["q01"][i].get<double>(), s[part]["q99"][i].get<double>());
  }
}

void run(const Args& args) {
  data::DatasetOptions o;
  o.dir = args.dir;
  if (!args.config.empty()) o.config = load_config(args.config).data;
  o.task_group_file = args.task_groups;
  o.split_file = args.split;
  o.use_cache = !args.no_cache;
  o.threads = args.threads;
  o.quiet = false;
  data::Dataset dataset(o);
  nlohmann::json report = dataset.report();
  report["norm_stats"] = nullptr;
  try {
    const NormStats stats = dataset.compute_stats();
    report["norm_stats"] = norm_stats_to_json(stats);
    if (!args.stats_out.empty()) save_norm_stats(args.stats_out, stats);
  } catch (const Error& e) {
    if (!args.stats_out.empty()) throw;  // asked for the file: no statistics is a failure
    report["norm_stats_error"] = e.what();
  }
  if (args.json) {
    std::printf("%s\n", report.dump(2).c_str());
  } else {
    print_human(report);
  }
}

void setup(CLI::App& root) {
  auto* cmd = root.add_subcommand("index", "Index a dataset directory into synchronised samples (SPEC §3) and report them");
  auto args = std::make_shared<Args>();
  cmd->add_option("--data", args->dir, "directory of .mcap recordings, one per sequence")->required();
  cmd->add_option("--config", args->config, "TOML config whose [data] section sets the sync parameters");
  cmd->add_option("--task-group", args->task_groups,
                  "JSON {\"<sequence>\": \"loading\"|\"driving\"} for recordings without a sensvla metadata scenario");
  cmd->add_option("--split", args->split, "JSON {\"train\": [...], \"val\": [...], \"test\": [...]} instead of the hash split");
  cmd->add_option("--stats-out", args->stats_out, "write the training split's normalisation statistics here (JSON)");
  cmd->add_option("--threads", args->threads, "recordings indexed in parallel")->check(CLI::PositiveNumber);
  cmd->add_flag("--no-cache", args->no_cache, "neither read nor write DIR/index/");
  cmd->add_flag("--json", args->json, "print one JSON document on stdout");
  cmd->callback([args] { run(*args); });
}

}  // namespace

SENSVLA_COMMAND("index", setup);

}  // namespace sensvla::cli

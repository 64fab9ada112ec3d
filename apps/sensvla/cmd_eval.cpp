// `sensvla eval --checkpoint DIR --data DIR --out DIR [--on test|val]
//   [--ablations LIST] [--draws K] [--seed S] [--save-predictions] [--json]`:
// the SPEC §7 evaluation of one checkpoint on the test split, or the
// validation split with --on val (eval/evaluator.h).
#include <cstdio>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/device.h"
#include "core/error.h"
#include "data/split.h"
#include "eval/evaluator.h"

namespace sensvla::cli {
namespace {

struct EvalArgs {
  eval::EvalOptions options;
  std::string ablations = "full,img-blur,no-state-hist,no-bev,no-cam";
  std::string on = "test";
  bool json = false;
};

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

void print_view(const nlohmann::json& view, const char* title) {
  std::printf("%s\n%-14s %8s %6s %8s %8s %8s\n", title, "ablation", "Agg", "Δ×", "vx", "dx+dy", "FDE");
  for (const auto& name : eval::all_ablations()) {
    if (!view.contains(name)) continue;
    const auto& a = view[name];
    const auto& g = a["groups"]["aggregate"];
    std::printf("%-14s %8.4f %6.2f %8.4f %8.4f %8.4f\n", name.c_str(), a["agg_z"].get<double>(),
                a["delta_x"].get<double>(), g["rmse"]["vx"].get<double>(), g["rmse"]["dx+dy"].get<double>(),
                g["fde"].get<double>());
  }
}

void print_summary(const nlohmann::json& doc) {
  std::printf("%s on %lld %s samples of %zu sequences (seed %lld, %d draw(s)) -> %s\n",
              doc["model"].get<std::string>().c_str(), static_cast<long long>(doc["samples"].get<int64_t>()),
              doc["scored_split"].get<std::string>().c_str(), doc["scored_sequences"].size(),
              static_cast<long long>(doc["seed"].get<int64_t>()), doc["draws"].get<int>(),
              doc["out"].get<std::string>().c_str());
  print_view(doc["ablations"], "headline: draw 0, the executed draw");
  if (doc.contains("draw_mean"))
    print_view(doc["draw_mean"], ("mean of the " + std::to_string(doc["draws"].get<int>()) + " draws").c_str());
  std::printf("%.0f s; report: %s/report.md\n", doc["seconds"].get<double>(), doc["out"].get<std::string>().c_str());
}

void setup(CLI::App& root) {
  auto a = std::make_shared<EvalArgs>();
  auto& o = a->options;
  auto* cmd = root.add_subcommand("eval", "Evaluate a checkpoint on the test split (SPEC §7 metrics and ablations)");
  cmd->add_option("--checkpoint", o.checkpoint_dir, "policy checkpoint directory (a run's best/ or last/)")->required();
  cmd->add_option("--data", o.data_dir, "dataset directory of .mcap recordings")->required();
  cmd->add_option("--split", o.split_file, "split file {\"train\", \"val\", \"test\": [names]} (default: hash split)");
  cmd->add_option("--on", a->on, "the split scored: test (default) or val");
  cmd->add_option("--out", o.out_dir, "output directory (metrics.json, report.md, CSVs)")->required();
  cmd->add_option("--ablations", a->ablations, "comma-separated subset of full,img-blur,no-state-hist,no-bev,no-cam");
  cmd->add_option("--draws,--samples", o.draws,
                  "flow draws K per sample (default 1); draw 0 is the headline, K > 1 adds the draw mean and best-of-K");
  cmd->add_option("--seed", o.seed, "noise seed (default: flow.noise_seed of the checkpoint)");
  cmd->add_option("--blur-sigma", o.blur_sigma, "img-blur Gaussian sigma in pixels (default 3)");
  cmd->add_option("--stride", o.stride, "evaluate every N-th sample of the split (default 1: all)");
  cmd->add_option("--max-samples", o.max_samples, "evaluate only the first N samples of the split");
  cmd->add_option("--batch", o.batch_size, "batch size (default: train.batch_size of the checkpoint)");
  cmd->add_flag("--save-predictions", o.save_predictions, "also write predictions.jsonl (physical units)");
  cmd->add_flag("--allow-other-data", o.allow_other_data,
                "evaluate on data whose training-split statistics differ from the checkpoint's");
  cmd->add_option("--device", o.device, "cpu, cuda or cuda:N");
  cmd->add_option("--threads", o.threads, "torch intra-op threads");
  cmd->add_option("--workers", o.workers, "data loader threads (default 2)");
  cmd->add_flag("--quiet", o.quiet, "no progress bar");
  cmd->add_flag("--json", a->json, "print metrics.json on stdout");
  cmd->callback([a] {
    (void)parse_device(a->options.device);  // refused before any work
    a->options.ablations = split_list(a->ablations);
    a->options.split = data::parse_split(a->on, "--on");
    if (a->options.split == data::Split::Train) throw_bad_input("--on: \"train\", expected test or val (scores on the training split mean nothing)");
    a->options.quiet = a->options.quiet || a->json;
    auto doc = eval::evaluate(a->options);
    if (a->json) {
      std::printf("%s\n", doc.dump(2).c_str());
    } else {
      print_summary(doc);
    }
  });
}

SENSVLA_COMMAND("eval", setup);

}  // namespace
}  // namespace sensvla::cli

// `sensvla pretrain-bev --data DIR --out DIR [--config FILE] [--steps N]
//   [--batch N] [--lr X] [--seed S] [--val-every N] [--json] [--quiet]`:
// pretrains the PointPillars encoder on the simulator's /ground_truth/bev
// maps and writes an encoder directory that `sensvla train --bev-encoder`
// and policy::build_policy_model load (lidar/bev_pretrain_run.h).
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "flag_text.h"
#include "core/config.h"
#include "core/format.h"
#include "lidar/bev_pretrain_run.h"

namespace sensvla::cli {
namespace {

// Numeric flags are taken as text (flag_text.h).
struct PretrainArgs {
  std::string config, data, out, split;
  std::vector<std::string> overrides;
  std::string steps, batch, lr, seed, val_every, val_samples, workers, threads, checkpoint_every;
  lidar::PretrainBevOptions options;
  bool json = false, quiet = false, no_balance = false, resume = false;
};

std::string figure(const nlohmann::json& v, const char* format) {
  return v.is_null() ? "n/a" : format_number(format, v.get<double>());
}

void print_human(const nlohmann::json& s) {
  const auto& val = s["val"];
  std::printf("%s: encoder (%s, B %s) after %lld steps of %lld, loss %.3f -> %.3f, %.1f samples/s, %.0f s\n",
              s["out"].get<std::string>().c_str(), s["config"].get<std::string>().c_str(), s["bev_shape"].dump().c_str(),
              static_cast<long long>(s["steps"].get<int64_t>()), static_cast<long long>(s["batch"].get<int64_t>()),
              s["loss"]["first"].get<double>(), s["loss"]["last"].get<double>(), s["samples_per_s"].get<double>(),
              s["seconds"]["total"].get<double>());
  std::printf("validation (%lld samples): occupancy IoU %s, pile %s, wall %s, dump target %s, rock %s, "
              "height MAE %s m\n",
              static_cast<long long>(s["samples"]["val_evaluated"].get<int64_t>()),
              figure(val["occupancy_iou"], "%.3f").c_str(), figure(val["iou"]["pile"], "%.3f").c_str(),
              figure(val["iou"]["wall"], "%.3f").c_str(), figure(val["iou"]["dump_target"], "%.3f").c_str(),
              figure(val["iou"]["rock"], "%.3f").c_str(), figure(val["height_mae_m"], "%.2f").c_str());
}

void run_pretrain(PretrainArgs& a) {
  lidar::PretrainBevOptions& o = a.options;
  o.steps = flag_int(a.steps, "--steps", o.steps);
  o.batch = flag_int(a.batch, "--batch", o.batch);
  o.lr = flag_real(a.lr, "--lr", o.lr);
  o.seed = flag_seed(a.seed, "--seed");
  o.val_every = flag_int(a.val_every, "--val-every", o.val_every);
  o.val_samples = flag_int(a.val_samples, "--val-samples", o.val_samples);
  o.workers = static_cast<int>(flag_int(a.workers, "--workers", o.workers));
  o.threads = static_cast<int>(flag_int(a.threads, "--threads", o.threads));
  o.checkpoint_every = flag_int(a.checkpoint_every, "--checkpoint-every", o.checkpoint_every);
  o.resume = a.resume;
  o.config = a.config.empty() ? parse_config("", "defaults", a.overrides) : load_config(a.config, a.overrides);
  o.data_dir = a.data;
  o.out_dir = a.out;
  o.split_file = a.split;
  o.balance_task_groups = !a.no_balance;
  o.quiet = a.quiet || a.json;
  const nlohmann::json summary = lidar::pretrain_bev(o);
  if (a.json) {
    std::printf("%s\n", summary.dump(2).c_str());
    return;
  }
  print_human(summary);
}

void setup(CLI::App& root) {
  auto a = std::make_shared<PretrainArgs>();
  auto* cmd = root.add_subcommand("pretrain-bev", "Pretrain the PointPillars BEV encoder on the simulator's ground truth");
  cmd->add_option("--data", a->data, "dataset directory of simulated .mcap recordings (with /ground_truth/bev)")
      ->required();
  cmd->add_option("--out", a->out, "encoder directory to write (encoder.safetensors, config.json, metrics.json)")
      ->required();
  cmd->add_option("--config", a->config, "config TOML (default: the built-in sensvla-2b; configs/tiny.toml for CPU)");
  cmd->add_option("--set", a->overrides, "override a config key, e.g. --set lidar.pfn_channels=32 (repeatable)");
  cmd->add_option("--split", a->split, "split file {\"train\": [...], \"val\": [...]} (default: hash split)");
  const lidar::PretrainBevOptions defaults;
  auto text = [](double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  };
  cmd->add_option("--steps", a->steps, "optimizer steps (default " + text(defaults.steps) + ")");
  cmd->add_option("--batch", a->batch, "samples per step (default " + text(defaults.batch) + ")");
  cmd->add_option("--lr", a->lr, "peak learning rate (default " + text(defaults.lr) + "; warm-up, then cosine decay)");
  cmd->add_option("--seed", a->seed, "seed of the weights and the sample order (default 0)");
  cmd->add_option("--val-every", a->val_every, "also validate every N steps (default: only at the end)");
  cmd->add_option("--val-samples", a->val_samples, "validation samples, spread over the val split (default " + text(defaults.val_samples) + ")");
  cmd->add_option("--workers", a->workers, "batch-building threads (default " + text(defaults.workers) + ")");
  cmd->add_option("--threads", a->threads, "torch intra-op threads (default: LibTorch's)");
  cmd->add_flag("--no-balance", a->no_balance,
                "draw training samples in shuffled epochs instead of evenly over the task groups");
  cmd->add_option("--checkpoint-every", a->checkpoint_every,
                  "write the training state to OUT.checkpoint/ every N steps (default " + text(defaults.checkpoint_every) +
                      "; 0: never)");
  cmd->add_flag("--resume", a->resume, "continue from OUT.checkpoint/ (same options) exactly where it stopped");
  cmd->add_flag("--quiet", a->quiet, "no progress bar");
  cmd->add_flag("--json", a->json, "print one JSON summary on stdout (the content of metrics.json)");
  cmd->callback([a] { run_pretrain(*a); });
}

SENSVLA_COMMAND("pretrain-bev", setup);

}  // namespace
}  // namespace sensvla::cli

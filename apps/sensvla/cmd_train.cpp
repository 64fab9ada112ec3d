// `sensvla train --config FILE --data DIR --out RUN_DIR [--model sensvla|baseline]
//   [--resume] [--bev-encoder DIR] [--vlm DIR] [--max-steps N] [--threads N] [--seed S]`:
// the training recipe of SPEC §6 (train/trainer.h). Data-parallel when
// started with RANK/WORLD_SIZE/MASTER_ADDR/MASTER_PORT (scripts/train-ddp.sh).
#include <cstdio>
#include <memory>
#include <optional>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/config.h"
#include "core/device.h"
#include "core/error.h"
#include "train/trainer.h"

namespace sensvla::cli {
namespace {

struct TrainArgs {
  std::string config, data, out, model = "sensvla", vlm, bev, split, device = "auto", cache_dir;
  std::vector<std::string> overrides;
  bool resume = false, json = false, quiet = false, no_cache = false;
  int64_t max_steps = 0, val_every = 0, save_every = 0, val_batches = 0, dump_gradients = 0;
  int threads = 0, workers = 2, image_width = 0, image_height = 0;
  std::optional<int64_t> seed;
};

void run_train(const TrainArgs& a) {
  (void)parse_device(a.device, "--device", /*allow_auto=*/true);  // refused before any work
  train::TrainOptions o;
  o.config = load_config(a.config, a.overrides);
  if (a.seed) o.config.train.seed = *a.seed;
  o.data_dir = a.data;
  o.split_file = a.split;
  o.run_dir = a.out;
  o.model = a.model;
  o.vlm_dir = a.vlm;
  o.bev_encoder_dir = a.bev;
  o.resume = a.resume;
  o.max_steps = a.max_steps;
  o.val_every = a.val_every;
  if (a.save_every < 0) throw_bad_input("--save-every: " + std::to_string(a.save_every) + ", expected 0 (off) or a step count");
  o.save_every = a.save_every;
  o.val_batches = a.val_batches;
  o.threads = a.threads;
  o.workers = a.workers;
  o.image_width = a.image_width;
  o.image_height = a.image_height;
  o.device = a.device;
  o.cache_encoders = !a.no_cache;
  o.cache_dir = a.cache_dir;
  o.dump_gradients_step = a.dump_gradients;
  o.quiet = a.quiet || a.json;
  auto summary = train::train(o);
  if (a.json) {
    std::printf("%s\n", summary.dump(2).c_str());
    return;
  }
  std::printf("%s: %lld steps, final loss %.4f, best validation Agg %s, %.1f samples/s, %.0f s\n", a.out.c_str(),
              static_cast<long long>(summary["steps"].get<int64_t>()), summary["final_loss"].get<double>(),
              summary["best_val_agg_z"].is_null() ? "n/a" : std::to_string(summary["best_val_agg_z"].get<double>()).c_str(),
              summary["samples_per_s"].get<double>(), summary["seconds"].get<double>());
  const auto& lora = summary["lora"];
  std::printf("LoRA frozen for steps 1-%lld, trained in %lld of %lld steps\n",
              static_cast<long long>(lora["frozen_steps"].get<int64_t>()),
              static_cast<long long>(lora["trained_steps"].get<int64_t>()),
              static_cast<long long>(lora["total_steps"].get<int64_t>()));
  if (const auto& c = summary["encoder_cache"]; !c.is_null()) {
    std::printf("encoder cache %s: %lld hits, %lld misses, %.1f MB on disk\n", c["dir"].get<std::string>().c_str(),
                static_cast<long long>(c["hits"].get<int64_t>()), static_cast<long long>(c["misses"].get<int64_t>()),
                double(c["bytes"].get<int64_t>()) / 1e6);
  }
}

void setup(CLI::App& root) {
  auto a = std::make_shared<TrainArgs>();
  auto* cmd = root.add_subcommand("train", "Train a sensvla or baseline policy (SPEC §6 recipe)");
  cmd->add_option("--config", a->config, "config TOML (configs/tiny.toml, configs/sensvla-2b.toml)")->required();
  cmd->add_option("--set", a->overrides, "override a config key, e.g. --set train.epochs=2 (repeatable)");
  cmd->add_option("--data", a->data, "dataset directory of .mcap recordings")->required();
  cmd->add_option("--split", a->split, "split file {\"train\", \"val\", \"test\": [names]} (default: hash split); validates on val");
  cmd->add_option("--out", a->out, "run directory (checkpoints, metrics.jsonl, loss.png)")->required();
  cmd->add_option("--model", a->model, "sensvla or baseline")->check(CLI::IsMember({"sensvla", "baseline"}));
  cmd->add_option("--vlm", a->vlm, "Qwen3-VL checkpoint directory (default: vlm.checkpoint of the config)");
  cmd->add_option("--bev-encoder", a->bev, "frozen PointPillars encoder directory (sensvla)");
  cmd->add_flag("--resume", a->resume, "continue the run in --out from its last/ checkpoint");
  cmd->add_option("--max-steps", a->max_steps, "stop after N optimizer steps (default: the config's epochs)");
  cmd->add_option("--val-every", a->val_every, "also validate every N steps (default: once per epoch)");
  cmd->add_option("--save-every", a->save_every, "also write last/ every N steps without validating (resumable)");
  cmd->add_option("--val-batches", a->val_batches, "validation batches (default: the whole split)");
  cmd->add_option("--threads", a->threads, "torch intra-op threads");
  cmd->add_option("--workers", a->workers, "data loader threads (default 2)");
  cmd->add_option("--image-width", a->image_width, "resize camera views to this width (default: as recorded)");
  cmd->add_option("--image-height", a->image_height, "resize camera views to this height");
  cmd->add_option("--seed", a->seed, "training seed (overrides train.seed)");
  cmd->add_option("--device", a->device, "auto (CUDA when available), cpu, cuda or cuda:N");
  cmd->add_flag("--no-encoder-cache", a->no_cache, "recompute the frozen ViT and BEV encoders every step");
  cmd->add_option("--cache-dir", a->cache_dir, "frozen-encoder cache directory (default RUN_DIR/cache; may be shared)");
  cmd->add_option("--dump-gradients", a->dump_gradients,
                  "write step N's averaged gradients to RUN_DIR/gradients-step-N.safetensors (checks)");
  cmd->add_flag("--quiet", a->quiet, "no progress bar");
  cmd->add_flag("--json", a->json, "print one JSON summary on stdout");
  cmd->callback([a] { run_train(*a); });
}

SENSVLA_COMMAND("train", setup);

}  // namespace
}  // namespace sensvla::cli

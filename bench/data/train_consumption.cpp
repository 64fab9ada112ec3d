// A few real tiny training steps per model (see train_consumption.h).
#include "train_consumption.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/build_paths.h"
#include "core/config.h"
#include "core/error.h"
#include "core/timer.h"
#include "harness/stats.h"
#include "lidar/encoder.h"
#include "lidar/encoder_io.h"
#include "train/trainer.h"
#include "vlm/random_checkpoint.h"

namespace sensvla::bench {
namespace fs = std::filesystem;

namespace {

// samples_per_s of every optimizer step the run logged, in step order.
std::vector<double> step_rates(const std::string& metrics_path) {
  std::ifstream in(metrics_path);
  if (!in) throw_bad_input(metrics_path + ": the training run wrote no metrics");
  std::vector<double> rates;
  for (std::string line; std::getline(in, line);) {
    auto j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_discarded() && j.contains("loss") && j.contains("samples_per_s"))
      rates.push_back(j["samples_per_s"].get<double>());
  }
  return rates;
}

}  // namespace

std::vector<TrainRate> measure_tiny_training(const std::string& data_dir, const std::string& work_dir,
                                             const std::string& tokenizer, int steps, int warmup) {
  const std::string tok = !tokenizer.empty() ? tokenizer : build_paths::qwen3_tokenizer_json();
  if (!fs::exists(tok)) throw_bad_input("--tokenizer: " + tok + ": missing");
  if (steps <= warmup) throw_bad_input("--train-steps must exceed the " + std::to_string(warmup) + " warm-up steps");
  Config config = load_config(build_paths::source_path("configs/tiny.toml"));

  // The demo's recipe: a random tiny Qwen3-VL with the config's decoder
  // layers and the real tokenizer; a PointPillars encoder for the config's grid.
  const std::string vlm_dir = work_dir + "/vlm", bev_dir = work_dir + "/bev";
  vlm::RandomCheckpointOptions ro;
  ro.tokenizer_json = tok;
  vlm::write_random_checkpoint(vlm_dir, vlm::tiny_qwen3vl_config(config.vlm.n_layers), ro);
  config.vlm.checkpoint = vlm_dir;
  torch::manual_seed(77);
  lidar::PointPillarsEncoder encoder(config.lidar);
  lidar::save_encoder(*encoder, config, bev_dir);

  std::vector<TrainRate> out;
  for (const char* model : {"baseline", "sensvla"}) {
    train::TrainOptions o;
    o.config = config;
    o.data_dir = data_dir;
    o.run_dir = work_dir + "/train-" + model;
    o.model = model;
    o.vlm_dir = vlm_dir;
    if (std::string(model) == "sensvla") o.bev_encoder_dir = bev_dir;
    o.max_steps = steps;
    o.val_batches = 1;  // the run ends with a validation; one batch keeps it short
    o.quiet = true;
    fs::remove_all(o.run_dir);
    Stopwatch watch;
    train::train(o);
    TrainRate r;
    r.model = model;
    r.run_seconds = watch.seconds();
    r.step_rates = step_rates(o.run_dir + "/metrics.jsonl");
    if (static_cast<int>(r.step_rates.size()) <= warmup)
      throw_internal(std::string(model) + ": " + std::to_string(r.step_rates.size()) + " steps logged, expected " +
                     std::to_string(steps));
    r.samples_per_s = median(std::vector<double>(r.step_rates.begin() + warmup, r.step_rates.end()));
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace sensvla::bench

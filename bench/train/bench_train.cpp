// bench_train [--config tiny|sensvla-2b|FILE] [--device cpu|cuda] [--batch N] [--duration S]
// [--epochs N] [--models baseline,sensvla] [--bf16] [--keep DIR] [--json]:
// training throughput of a config (default `tiny`) on demo-preset simulator data
// (one loading and one driving sequence), with and without frozen-encoder
// caching (train/encoder_cache.h), measured in the same run.
//
// Each run trains N epochs; the figure is samples/s of the optimizer steps
// (validation excluded) in epoch 1 (cold: every encoder output computed and
// stored) and in the last epoch (warm: every one read back, and for sensVLA
// no lidar read at all). The cache's disk use is reported per sample.
// The VLM and the BEV encoder are random (throughput does not depend on
// their values): a tiny Qwen3-VL for `tiny`, the real Qwen3-VL-2B shapes
// (bf16) for any other config; the tokenizer is the real Qwen3 one. For the
// issue's CUDA figure: --config sensvla-2b --device cuda --batch 16 --bf16
// (peak memory: read nvidia-smi beside it; the CPU build has no CUDA
// allocator statistics to ask).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/build_paths.h"
#include "core/config.h"
#include "core/error.h"
#include "core/timer.h"
#include "lidar/encoder.h"
#include "lidar/encoder_io.h"
#include "sim/simulator.h"
#include "train/trainer.h"
#include "vlm/random_checkpoint.h"

namespace fs = std::filesystem;
using namespace sensvla;

namespace {

struct Args {
  std::string config = "tiny", device = "cpu";
  int batch = 0;  // 0: the config's
  double duration_s = 12;
  int epochs = 2;
  std::vector<std::string> models = {"baseline", "sensvla"};
  bool bf16 = false;
  std::string keep;
  bool json = false;
};

struct EpochRate {
  double samples = 0, seconds = 0;
  double rate() const { return seconds > 0 ? samples / seconds : 0; }
};

// Samples/s per epoch from metrics.jsonl (step time = batch / samples_per_s).
std::vector<EpochRate> epoch_rates(const std::string& run_dir, int batch) {
  std::vector<EpochRate> out;
  std::ifstream in(run_dir + "/metrics.jsonl");
  for (std::string line; std::getline(in, line);) {
    auto j = nlohmann::json::parse(line);
    if (!j.contains("samples_per_s")) continue;
    const auto e = j["epoch"].get<size_t>();
    if (out.size() <= e) out.resize(e + 1);
    out[e].samples += batch;
    out[e].seconds += batch / j["samples_per_s"].get<double>();
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  try {
    for (int i = 1; i < argc; ++i) {
      std::string s = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw_bad_input(s + ": expected a value");
        return argv[++i];
      };
      if (s == "--config") a.config = value();
      else if (s == "--device") a.device = value();
      else if (s == "--batch") a.batch = std::stoi(value());
      else if (s == "--duration") a.duration_s = std::stod(value());
      else if (s == "--epochs") a.epochs = std::stoi(value());
      else if (s == "--models") {
        a.models.clear();
        std::stringstream ss(value());
        for (std::string m; std::getline(ss, m, ',');) a.models.push_back(m);
      } else if (s == "--bf16") a.bf16 = true;
      else if (s == "--keep") a.keep = value();
      else if (s == "--json") a.json = true;
      else if (s == "--help") {
        std::printf("bench_train [--config tiny|sensvla-2b|FILE] [--device cpu|cuda] [--batch N] [--duration S] [--epochs N]\n"
                    "            [--models baseline,sensvla] [--bf16] [--keep DIR] [--json]\n");
        return 0;
      } else {
        throw_bad_input("unknown argument '" + s + "'");
      }
    }
    if (a.epochs < 2) throw_bad_input("--epochs: at least 2 (the last epoch is the warm-cache one)");

    const fs::path work = a.keep.empty() ? fs::temp_directory_path() / ("sensvla-bench-train-" + std::to_string(::getpid()))
                                         : fs::path(a.keep);
    fs::create_directories(work);
    if (a.device != "cpu" && a.device != "cuda") throw_bad_input("--device: expected cpu or cuda, got '" + a.device + "'");
    const bool tiny = a.config == "tiny";
    const std::string config_path = a.config.find('/') == std::string::npos && a.config.find(".toml") == std::string::npos
                                        ? sensvla::build_paths::source_path("configs/" + a.config + ".toml")
                                        : a.config;
    Config config = load_config(config_path);
    config.train.epochs = a.epochs;
    config.train.bf16 = a.bf16;
    if (a.batch > 0) config.train.batch_size = a.batch;

    Stopwatch setup;
    const std::string data = (work / "data").string();
    for (const char* scenario : {"loading", "driving"}) {
      sim::SimOptions so;
      so.scenario = scenario;
      so.duration_s = a.duration_s;
      so.seed = scenario[0] == 'l' ? 0 : 1;
      sim::validate(so);
      sim::simulate_dataset(so, data, 1, 2);
    }
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(data))
      if (e.path().extension() == ".mcap") names.push_back(e.path().stem().string());
    nlohmann::json split = {{"train", names}, {"val", nlohmann::json::array()}};  // throughput only: no validation
    std::ofstream((work / "split.json").string()) << split.dump();
    vlm::RandomCheckpointOptions ro;
    ro.tokenizer_json = sensvla::build_paths::qwen3_tokenizer_json();
    if (!tiny) ro.dtype = torch::kBFloat16;
    vlm::write_random_checkpoint((work / "vlm").string(),
                                 tiny ? vlm::tiny_qwen3vl_config(config.vlm.n_layers) : vlm::qwen3vl_2b_config(), ro);
    torch::manual_seed(0);
    lidar::PointPillarsEncoder encoder(config.lidar);
    lidar::save_encoder(*encoder, config, (work / "bev").string());
    const double setup_s = setup.seconds();

    nlohmann::json rows = nlohmann::json::array();
    for (const auto& model : a.models) {
      double uncached = 0;
      for (bool cache : {false, true}) {
        train::TrainOptions o;
        o.config = config;
        o.data_dir = data;
        o.split_file = (work / "split.json").string();
        o.run_dir = (work / (model + (cache ? "-cache" : "-plain"))).string();
        fs::remove_all(o.run_dir);
        o.model = model;
        o.vlm_dir = (work / "vlm").string();
        if (model == "sensvla") o.bev_encoder_dir = (work / "bev").string();
        o.val_batches = 1;
        o.device = a.device;
        o.cache_encoders = cache;
        o.quiet = true;
        auto summary = train::train(o);
        auto rates = epoch_rates(o.run_dir, config.train.batch_size);
        const double first = rates.front().rate(), last = rates.back().rate();
        if (!cache) uncached = last;
        nlohmann::json row = {{"model", model}, {"encoder_cache", cache}, {"first_epoch_samples_per_s", first},
                              {"last_epoch_samples_per_s", last}, {"steps", summary["steps"]},
                              {"autocast", summary["autocast"]}};
        if (cache) {
          const auto& c = summary["encoder_cache"];
          // one entry per sample and frozen encoder (ViT; and PointPillars for sensvla)
          const int64_t entries = c["misses"].get<int64_t>() / (model == "sensvla" ? 2 : 1);
          row["cache_bytes"] = c["bytes"];
          row["cache_entries"] = entries;
          row["speedup_vs_uncached"] = uncached > 0 ? last / uncached : 0;
        }
        rows.push_back(row);
      }
    }
    if (a.keep.empty()) fs::remove_all(work);

    nlohmann::json doc = {{"benchmark", "train"},
                          {"config", config.name},
                          {"device", a.device},
                          {"data", std::to_string(static_cast<int>(a.duration_s)) + " s loading + " +
                                       std::to_string(static_cast<int>(a.duration_s)) + " s driving, demo preset"},
                          {"batch", config.train.batch_size},
                          {"epochs", a.epochs},
                          {"threads", torch::get_num_threads()},
                          {"setup_seconds", setup_s},
                          {"runs", rows}};
    if (a.json) {
      std::printf("%s\n", doc.dump(2).c_str());
      return 0;
    }
    std::printf("training throughput, %s config on %s, batch %d, %d epochs, %d torch threads (%s)\n",
                config.name.c_str(), a.device.c_str(), config.train.batch_size, a.epochs, torch::get_num_threads(),
                doc["data"].get<std::string>().c_str());
    std::printf("%-9s %-6s %-9s %14s %14s %10s %14s\n", "model", "cache", "autocast", "epoch 1 [1/s]", "last ep. [1/s]",
                "vs plain", "cache MB/sample");
    for (const auto& r : rows) {
      const bool cache = r["encoder_cache"].get<bool>();
      std::printf("%-9s %-6s %-9s %14.1f %14.1f %10s %14s\n", r["model"].get<std::string>().c_str(), cache ? "on" : "off",
                  r["autocast"].get<std::string>().c_str(), r["first_epoch_samples_per_s"].get<double>(),
                  r["last_epoch_samples_per_s"].get<double>(),
                  cache ? (std::to_string(r["speedup_vs_uncached"].get<double>()).substr(0, 4) + "x").c_str() : "-",
                  cache ? std::to_string(double(r["cache_bytes"].get<int64_t>()) / 1e6 /
                                         std::max<int64_t>(1, r["cache_entries"].get<int64_t>()))
                              .substr(0, 5)
                              .c_str()
                        : "-");
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_train: %s\n", e.what());
    return e.exit_code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_train: %s\n", e.what());
    return 1;
  }
  return 0;
}

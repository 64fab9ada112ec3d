// `sensvla vlm ...`: the Qwen3-VL backbone from the command line.
//   make-random  write a random checkpoint in the Hugging Face layout
//                (tiny: tests and the demo; 2b: the real shapes, for benchmarks)
//   check        load a checkpoint strictly through the weight table,
//                optionally truncated, and report what was read
#include <CLI/CLI.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/error.h"
#include "core/timer.h"
#include "vlm/model.h"
#include "vlm/random_checkpoint.h"

namespace sensvla::cli {
namespace {

torch::Dtype parse_dtype(const std::string& name) {
  if (name == "f32" || name == "float32") return torch::kFloat32;
  if (name == "bf16" || name == "bfloat16") return torch::kBFloat16;
  if (name == "f16" || name == "float16") return torch::kFloat16;
  throw_bad_input("--dtype: expected f32, bf16 or f16, found '" + name + "'");
}

struct MakeRandomArgs {
  std::string preset, out, dtype, tokenizer;
  int64_t layers = 0;
  uint64_t seed = 0;
  int shards = 1;
  bool json = false;
};

void make_random(const MakeRandomArgs& args) {
  // Issue 6 spells the presets qwen3vl-tiny / qwen3vl-2b: accept both.
  MakeRandomArgs a = args;
  if (a.preset.rfind("qwen3vl-", 0) == 0) a.preset = a.preset.substr(8);
  if (a.preset != "tiny" && a.preset != "2b")
    throw_bad_input("--preset: expected tiny or 2b, found '" + a.preset + "'");
  auto config = a.preset == "tiny" ? vlm::tiny_qwen3vl_config(a.layers > 0 ? a.layers : 4) : vlm::qwen3vl_2b_config();
  if (a.preset == "2b" && a.layers > 0) {
    config.text.num_hidden_layers = a.layers;
    config.validate("--layers");
  }
  vlm::RandomCheckpointOptions o;
  o.seed = a.seed;
  o.dtype = parse_dtype(!a.dtype.empty() ? a.dtype : a.preset == "tiny" ? "f32" : "bf16");
  o.shards = a.shards;
  o.tokenizer_json = a.tokenizer;
  Stopwatch timer;
  auto info = vlm::write_random_checkpoint(a.out, config, o);
  if (a.json) {
    nlohmann::json j = {{"out", a.out},
                        {"preset", a.preset},
                        {"files", info.files},
                        {"tensors", info.tensors},
                        {"parameters", info.parameters},
                        {"bytes", info.bytes},
                        {"text_layers", config.text.num_hidden_layers},
                        {"seconds", timer.seconds()}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf(
        "%s: random Qwen3-VL (%s, %lld text layers): %lld tensors, %llu parameters, %llu bytes in %zu file(s)\n",
        a.out.c_str(), a.preset.c_str(), static_cast<long long>(config.text.num_hidden_layers),
        static_cast<long long>(info.tensors), static_cast<unsigned long long>(info.parameters),
        static_cast<unsigned long long>(info.bytes), info.files.size());
  }
}

struct CheckArgs {
  std::string dir, dtype = "f32";
  int64_t layers = 0;
  bool json = false;
};

void check(const CheckArgs& a) {
  vlm::Qwen3VLOptions o;
  o.n_layers = a.layers;
  o.dtype = parse_dtype(a.dtype);
  o.state_mlp_hidden = 0;
  Stopwatch timer;
  auto loaded = vlm::load_qwen3vl(a.dir, o);
  const auto& r = loaded.report;
  if (a.json) {
    nlohmann::json j = {{"dir", a.dir},
                        {"n_layers", loaded.model->n_layers()},
                        {"tensors", r.tensors},
                        {"bytes", r.bytes},
                        {"dropped_tensors", r.dropped},
                        {"unused", r.unused},
                        {"absent_optional", r.absent_optional},
                        {"seconds", timer.seconds()}};
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf(
      "%s: %lld of %lld decoder blocks, %lld tensors (%llu bytes) loaded, %lld tensors of dropped blocks "
      "not read, %zu unused\n",
      a.dir.c_str(), static_cast<long long>(loaded.model->n_layers()),
      static_cast<long long>(loaded.model->config.text.num_hidden_layers), static_cast<long long>(r.tensors),
      static_cast<unsigned long long>(r.bytes), static_cast<long long>(r.dropped), r.unused.size());
  for (const auto& u : r.unused) std::printf("  unused %s\n", u.c_str());
}

void setup(CLI::App& root) {
  auto* vlm = root.add_subcommand("vlm", "Qwen3-VL backbone: random checkpoints, strict loading");
  vlm->require_subcommand(1);

  auto* mk = vlm->add_subcommand("make-random", "Write a random Qwen3-VL checkpoint in the Hugging Face layout");
  auto ma = std::make_shared<MakeRandomArgs>();
  mk->add_option(
        "--preset", ma->preset,
        "tiny (every code path, small widths) or 2b (Qwen3-VL-2B shapes); qwen3vl-tiny / qwen3vl-2b also accepted")
      ->required();
  mk->add_option("--out", ma->out, "output directory")->required();
  mk->add_option("--layers", ma->layers, "decoder layers to write (default: tiny 4, 2b 28)");
  mk->add_option("--seed", ma->seed, "random seed (default 0)");
  mk->add_option("--dtype", ma->dtype, "f32, bf16 or f16 (default: tiny f32, 2b bf16)");
  mk->add_option("--shards", ma->shards, "number of safetensors shards (default 1)");
  mk->add_option("--tokenizer", ma->tokenizer, "tokenizer.json to copy beside the weights");
  mk->add_flag("--json", ma->json, "print one JSON document on stdout");
  mk->callback([ma] { make_random(*ma); });

  auto* ck = vlm->add_subcommand("check", "Load a checkpoint strictly through the weight table and report");
  auto ca = std::make_shared<CheckArgs>();
  ck->add_option("DIR", ca->dir, "Hugging Face checkpoint directory")->required();
  ck->add_option("--layers", ca->layers, "decoder blocks to keep (default: all)");
  ck->add_option("--dtype", ca->dtype, "f32, bf16 or f16 (default f32)");
  ck->add_flag("--json", ca->json, "print one JSON document on stdout");
  ck->callback([ca] { check(*ca); });
}

}  // namespace

SENSVLA_COMMAND("vlm", setup);

}  // namespace sensvla::cli

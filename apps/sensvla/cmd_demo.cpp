// `sensvla demo [--scale quick|full] [--out runs/demo] [--seed S] [--json]`:
// simulate, index, pretrain the BEV encoder, train the baseline and
// sensVLA, evaluate both with every ablation, draw pictures and write
// OUT/report.md (pipeline/demo.h). `make demo` runs the quick scale.
#include <cstdio>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/format.h"
#include "pipeline/demo.h"

namespace sensvla::cli {
namespace {

struct DemoArgs {
  pipeline::DemoOptions options;
  bool json = false;
};

void setup(CLI::App& root) {
  auto a = std::make_shared<DemoArgs>();
  auto& o = a->options;
  auto* cmd = root.add_subcommand(
      "demo", "The main job end to end: simulate, pretrain BEV, train baseline and sensVLA, evaluate, report");
  cmd->add_option("--scale", o.scale, "quick (under 15 min on 2 cores, one training seed), full (the README's results: three training seeds per model) or smoke (a few minutes, for tests)")
      ->check(CLI::IsMember({"quick", "full", "smoke"}));
  cmd->add_option("--out", o.out_dir, "output directory (default runs/demo; a previous demo there is replaced)");
  cmd->add_option("--config", o.config, "model config (default configs/tiny.toml)");
  cmd->add_option("--tokenizer", o.tokenizer, "Qwen3 tokenizer.json (default: the pinned npm package's)");
  cmd->add_option("--seed", o.seed, "seed of the data, the weights and the evaluation noise (default 0); extra training seeds are S+1, S+2");
  cmd->add_option("--jobs", o.jobs, "simulation threads (default: all cores)");
  cmd->add_flag("--quiet", o.quiet, "no progress bars (stage lines still go to stderr)");
  cmd->add_flag("--json", a->json, "print demo.json on stdout");
  cmd->callback([a] {
    auto doc = pipeline::run_demo(a->options);
    if (a->json) {
      std::printf("%s\n", doc.dump(2).c_str());
      return;
    }
    std::printf("demo (%s) finished in %s: %s\n", doc["scale"].get<std::string>().c_str(),
                format_duration(doc["seconds"].get<double>()).c_str(), doc["report"].get<std::string>().c_str());
    for (const auto& f : doc["findings"]) {
      std::printf("  %s: %s (%s)\n", f["claim"].get<std::string>().c_str(),
                  f["verdict"].get<std::string>().c_str(), f["numbers"].get<std::string>().c_str());
    }
  });
}

SENSVLA_COMMAND("demo", setup);

}  // namespace
}  // namespace sensvla::cli

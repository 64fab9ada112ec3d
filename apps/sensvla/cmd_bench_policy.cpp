// `sensvla bench policy --config NAME [--device cpu|cuda] [--guided D] [--json]`: Policy::act
// latency per stage and end to end on a random-weight checkpoint of the
// config (bench/harness/policy_bench.h says what is measured and against what).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>

#include "command.h"
#include "core/device.h"
#include "harness/policy_bench.h"

namespace sensvla::cli {
namespace {

struct Args {
  policy::PolicyBenchOptions options;
  bool json = false;
};

void setup(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("policy", "Policy::act latency per stage and end to end (random weights)");
  auto a = std::make_shared<Args>();
  auto& o = a->options;
  cmd->add_option("--config", o.config, "configs/NAME.toml or a config path (default tiny)");
  cmd->add_option("--device", o.device, "cpu, cuda or cuda:N (default cpu)");
  cmd->add_option("--model", o.model, "sensvla or baseline (default sensvla)");
  cmd->add_option("--repeats", o.repeats, "timed act() calls (default 20)");
  cmd->add_option("--warmup", o.warmup, "untimed calls first (default 3)");
  cmd->add_option("--image-size", o.image_size, "side of both square views in pixels (default 384)");
  cmd->add_option("--points", o.points, "points in the fused cloud (default 60000)");
  cmd->add_option("--tokenizer", o.tokenizer, "tokenizer.json for the random VLM (default: third_party copy)");
  cmd->add_option("--guided", o.guided, "also time the guided (RTC) act with this many frozen steps (default 0: off)");
  cmd->add_flag("--json", a->json, "print one JSON document on stdout");
  cmd->callback([a] {
    (void)parse_device(a->options.device);  // refused before any work
    auto options = a->options;
    auto result = policy::run_policy_bench(options);
    std::printf("%s\n",
                a->json ? policy::policy_bench_json(result).c_str() : policy::policy_bench_text(result).c_str());
  });
}

SENSVLA_BENCH_COMMAND("policy", setup);

}  // namespace
}  // namespace sensvla::cli

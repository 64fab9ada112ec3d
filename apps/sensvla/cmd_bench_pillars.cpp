// `sensvla bench pillars`: pillarisation of a synthetic N-point cloud by the
// CPU fast path on T threads, with the tensor-op path and the naive
// reference measured in the same run; with --encoder also the encoder
// forward to B, the BEV tokens and the whole lidar path for the config's grid.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/config.h"
#include "core/device.h"
#include "core/progress.h"
#include "harness/pillar_bench.h"

namespace sensvla::cli {
namespace {

struct Args {
  lidar::PillarBenchOptions bench;
  std::string config;
  bool no_reference = false;
  bool json = false;
};

nlohmann::json to_json(const lidar::PillarBenchResult& result, const lidar::PillarBenchOptions& options,
                       const Config& config) {
  nlohmann::json j = {{"points", result.points},
                      {"pillars", result.pillars},
                      {"ms_median", result.cpu_ms_median},
                      {"thread_cpu_ms_median", result.cpu_thread_ms_median},
                      {"threads", options.threads},
                      {"repeats", options.repeats},
                      {"config", config.name},
                      {"grid", {config.lidar.grid_x(), config.lidar.grid_y()}},
                      {"tensor_path_device", options.device},
                      {"tensor_path_ms_median", result.tensor_ms_median},
                      {"dropped", {{"non_finite", result.stats.non_finite},
                                   {"out_of_range", result.stats.out_of_range},
                                   {"over_point_cap", result.stats.over_point_cap},
                                   {"in_dropped_pillars", result.stats.in_dropped_pillars},
                                   {"pillars_dropped", result.stats.pillars_dropped}}}};
  if (result.reference_ms_median > 0) {
    j["reference_ms_median"] = result.reference_ms_median;
    j["speedup_vs_reference"] = result.reference_ms_median / result.cpu_ms_median;
    j["reference_thread_cpu_ms_median"] = result.reference_thread_ms_median;
  }
  if (options.encoder) {
    j["encoder_ms_median"] = result.encoder_ms_median;
    j["encoder_thread_cpu_ms_median"] = result.encoder_thread_ms_median;
    j["tokens_ms_median"] = result.tokens_ms_median;
    j["lidar_path_ms_median"] = result.path_ms_median;
    j["bev_shape"] = {result.bev_channels, result.bev_height, result.bev_width};
  }
  return j;
}

void print_human(const lidar::PillarBenchResult& result, const lidar::PillarBenchOptions& options,
                 const Config& config) {
  std::printf("pillars (%s, %d x %d grid): %lld points -> %lld pillars\n", config.name.c_str(), config.lidar.grid_x(),
              config.lidar.grid_y(), static_cast<long long>(result.points), static_cast<long long>(result.pillars));
  std::printf("  cpu fast path, %d thread(s): %.3f ms median (calling thread's CPU time %.3f ms)\n", options.threads,
              result.cpu_ms_median, result.cpu_thread_ms_median);
  std::printf("  tensor-op path (%s):        %.3f ms median\n", options.device.c_str(), result.tensor_ms_median);
  if (result.reference_ms_median > 0) {
    std::printf("  naive reference:            %.3f ms median (fast path %.1fx faster)\n", result.reference_ms_median,
                result.reference_ms_median / result.cpu_ms_median);
  }
  if (options.encoder) {
    std::printf("  encoder -> B [%lld, %lld, %lld] (%s): %.3f ms; BEV tokens %.3f ms; whole path %.3f ms\n",
                static_cast<long long>(result.bev_channels), static_cast<long long>(result.bev_height),
                static_cast<long long>(result.bev_width), options.device.c_str(), result.encoder_ms_median, result.tokens_ms_median,
                result.path_ms_median);
  }
}

void run(const Args& a) {
  (void)parse_device(a.bench.device);  // refused before any work
  Config config = a.config.empty() ? Config{} : load_config(a.config);
  lidar::PillarBenchOptions o = a.bench;
  o.reference = !a.no_reference;
  Progress progress("bench pillars", lidar::pillar_bench_runs(o), ProgressOptions{"runs"});
  auto result = lidar::run_pillar_bench(config, o, [&] { progress.advance(); });
  progress.finish();
  if (a.json) {
    std::printf("%s\n", to_json(result, o, config).dump(2).c_str());
  } else {
    print_human(result, o, config);
  }
}

void setup(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("pillars", "Pillarisation (and optionally encoder) timings on a synthetic cloud");
  auto a = std::make_shared<Args>();
  cmd->add_option("--points", a->bench.points, "points in the synthetic cloud (default 300000)");
  cmd->add_option("--threads", a->bench.threads, "CPU threads (default 1)");
  cmd->add_option("--repeats", a->bench.repeats, "timed runs per figure, after one warm-up (default 20)");
  cmd->add_option("--config", a->config, "config TOML whose [lidar] grid is used (default: sensvla-2b)");
  cmd->add_option("--device", a->bench.device, "cpu or cuda: where the tensor path and the encoder run (default cpu)");
  cmd->add_option("--seed", a->bench.seed, "synthetic cloud seed (default 0)");
  cmd->add_flag("--encoder", a->bench.encoder, "also time the encoder forward, the BEV tokens and the whole path");
  cmd->add_flag("--no-reference", a->no_reference, "skip the naive reference");
  cmd->add_flag("--json", a->json, "print one JSON document on stdout");
  cmd->callback([a] { run(*a); });
}

}  // namespace

SENSVLA_BENCH_COMMAND("pillars", setup);

}  // namespace sensvla::cli

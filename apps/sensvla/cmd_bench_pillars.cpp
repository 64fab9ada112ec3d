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

nlohmann::json to_json(const lidar::PillarBenchResult& r, const lidar::PillarBenchOptions& o, const Config& c) {
  nlohmann::json j = {{"points", r.points},
                      {"pillars", r.pillars},
                      {"ms_median", r.cpu_ms_median},
                      {"thread_cpu_ms_median", r.cpu_thread_ms_median},
                      {"threads", o.threads},
                      {"repeats", o.repeats},
                      {"config", c.name},
                      {"grid", {c.lidar.grid_x(), c.lidar.grid_y()}},
                      {"tensor_path_device", o.device},
                      {"tensor_path_ms_median", r.tensor_ms_median},
                      {"dropped", {{"non_finite", r.stats.non_finite},
                                   {"out_of_range", r.stats.out_of_range},
                                   {"over_point_cap", r.stats.over_point_cap},
                                   {"in_dropped_pillars", r.stats.in_dropped_pillars},
                                   {"pillars_dropped", r.stats.pillars_dropped}}}};
  if (r.reference_ms_median > 0) {
    j["reference_ms_median"] = r.reference_ms_median;
    j["speedup_vs_reference"] = r.reference_ms_median / r.cpu_ms_median;
    j["reference_thread_cpu_ms_median"] = r.reference_thread_ms_median;
  }
  if (o.encoder) {
    j["encoder_ms_median"] = r.encoder_ms_median;
    j["encoder_thread_cpu_ms_median"] = r.encoder_thread_ms_median;
    j["tokens_ms_median"] = r.tokens_ms_median;
    j["lidar_path_ms_median"] = r.path_ms_median;
    j["bev_shape"] = {r.bev_channels, r.bev_height, r.bev_width};
  }
  return j;
}

void print_human(const lidar::PillarBenchResult& r, const lidar::PillarBenchOptions& o, const Config& c) {
  std::printf("pillars (%s, %d x %d grid): %lld points -> %lld pillars\n", c.name.c_str(), c.lidar.grid_x(),
              c.lidar.grid_y(), static_cast<long long>(r.points), static_cast<long long>(r.pillars));
  std::printf("  cpu fast path, %d thread(s): %.3f ms median (calling thread's CPU time %.3f ms)\n", o.threads,
              r.cpu_ms_median, r.cpu_thread_ms_median);
  std::printf("  tensor-op path (%s):        %.3f ms median\n", o.device.c_str(), r.tensor_ms_median);
  if (r.reference_ms_median > 0) {
    std::printf("  naive reference:            %.3f ms median (fast path %.1fx faster)\n", r.reference_ms_median,
                r.reference_ms_median / r.cpu_ms_median);
  }
  if (o.encoder) {
    std::printf("  encoder -> B [%lld, %lld, %lld] (%s): %.3f ms; BEV tokens %.3f ms; whole path %.3f ms\n",
                static_cast<long long>(r.bev_channels), static_cast<long long>(r.bev_height),
                static_cast<long long>(r.bev_width), o.device.c_str(), r.encoder_ms_median, r.tokens_ms_median,
                r.path_ms_median);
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

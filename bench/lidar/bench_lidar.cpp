// Lidar path benchmark without the CLI: pillarisation of a 300k-point
// synthetic cloud on one thread (target <= 10 ms, issue 8) against the naive
// reference measured in the same run, on the sensvla-2b grid, then the
// encoder forward and BEV tokens on the CPU for the tiny and sensvla-2b
// grids. `sensvla bench pillars` runs the same code with flags.
//   bench_lidar [points] [threads]
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/build_paths.h"
#include "core/config.h"
#include "harness/pillar_bench.h"

using namespace sensvla;

int main(int argc, char** argv) {
  lidar::PillarBenchOptions o;
  const std::string first = argc > 1 ? argv[1] : "";
  if (first == "--help" || first == "-h") {
    std::printf("usage: bench_lidar [POINTS [THREADS]]   (defaults 300000 1; `sensvla bench pillars --help` for the "
                "flags and --json)\n");
    return 0;
  }
  if (argc > 1) o.points = std::atoll(argv[1]);
  if (argc > 2) o.threads = std::atoi(argv[2]);
  if (argc > 3 || o.points < 1 || o.threads < 1) {
    std::fprintf(stderr, "usage: bench_lidar [POINTS [THREADS]] with positive counts\n");
    return 2;
  }
  for (const char* name : {"tiny", "sensvla-2b"}) {
    Config config = load_config(sensvla::build_paths::source_path(std::string("configs/") + name + ".toml"));
    o.encoder = true;
    o.repeats = std::string(name) == "tiny" ? 20 : 5;
    auto r = lidar::run_pillar_bench(config, o);
    std::printf("%s grid %d x %d, %lld points, %d thread(s): %lld pillars\n", name, config.lidar.grid_x(),
                config.lidar.grid_y(), static_cast<long long>(r.points), o.threads,
                static_cast<long long>(r.pillars));
    std::printf("  pillarise: fast path %.3f ms, tensor path %.3f ms, naive reference %.3f ms (%.1fx)\n",
                r.cpu_ms_median, r.tensor_ms_median, r.reference_ms_median, r.reference_ms_median / r.cpu_ms_median);
    std::printf("  thread CPU time: fast path %.3f ms, naive reference %.3f ms (%.1fx), encoder %.2f ms\n",
                r.cpu_thread_ms_median, r.reference_thread_ms_median,
                r.reference_thread_ms_median / r.cpu_thread_ms_median, r.encoder_thread_ms_median);
    std::printf("  encoder -> B [%lld, %lld, %lld]: %.2f ms; BEV tokens %.2f ms; whole path %.2f ms\n",
                static_cast<long long>(r.bev_channels), static_cast<long long>(r.bev_height),
                static_cast<long long>(r.bev_width), r.encoder_ms_median, r.tokens_ms_median, r.path_ms_median);
  }
  return 0;
}

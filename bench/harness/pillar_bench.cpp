// Lidar path timings (see pillar_bench.h). Each figure is the median of
// `repeats` runs after one untimed warm-up; CUDA work is synchronised before
// the clock stops.
#include "harness/pillar_bench.h"

#include <ATen/Parallel.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <time.h>

#include <algorithm>
#include <vector>

#include "core/device.h"
#include "core/error.h"
#include "core/timer.h"
#include "harness/stats.h"
#include "lidar/bev_tokens.h"
#include "lidar/encoder.h"
#include "lidar/pillars_reference.h"
#include "lidar/synthetic_cloud.h"

namespace sensvla::lidar {
namespace {

// CPU time of the calling thread: on one thread (where at::parallel_for
// runs inline) the cost of the work itself, whatever else the machine runs.
double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

struct Timer {
  bool cuda;
  const std::function<void()>& tick;
  double last_thread_cpu_ms = 0;  // median thread CPU time of the last median_ms call

  template <class F>
  double median_ms(int repeats, F&& run) {
    run();  // warm-up: allocator, caches, lazy initialisation
    sync();
    std::vector<double> ms, cpu;
    for (int r = 0; r < repeats; ++r) {
      Stopwatch watch;
      double cpu_start = thread_cpu_ms();
      run();
      sync();
      ms.push_back(watch.millis());
      cpu.push_back(thread_cpu_ms() - cpu_start);
      if (tick) tick();
    }
    last_thread_cpu_ms = bench::median(cpu);
    return bench::median(ms);
  }
  void sync() const {
    if (cuda) torch::cuda::synchronize();
  }
};


void bench_model(const Config& config, const PillarBenchOptions& options, Pillariser& pillariser,
                 const torch::Tensor& cloud, Timer& timer, PillarBenchResult& result) {
  torch::NoGradGuard no_grad;
  auto device = parse_device(options.device);
  PointPillarsEncoder encoder(config.lidar);
  BevTokenizer tokenizer(config);
  encoder->freeze();
  tokenizer->eval();
  encoder->to(device);
  tokenizer->to(device);
  auto points = cloud.to(device);
  auto pillars = pillariser.run(points);
  torch::Tensor bev;
  result.encoder_ms_median = timer.median_ms(options.repeats, [&] { bev = encoder->forward(pillars); });
  result.encoder_thread_ms_median = timer.last_thread_cpu_ms;
  result.tokens_ms_median = timer.median_ms(options.repeats, [&] { tokenizer->forward(bev); });
  result.path_ms_median =
      timer.median_ms(options.repeats, [&] { tokenizer->forward(encoder->forward(pillariser.run(points))); });
  result.bev_channels = bev.size(1);
  result.bev_height = bev.size(2);
  result.bev_width = bev.size(3);
}

}  // namespace

int64_t pillar_bench_runs(const PillarBenchOptions& o) {
  return 2 * o.repeats + (o.reference ? 3 : 0) + (o.encoder ? 3 * o.repeats : 0);
}

PillarBenchResult run_pillar_bench(const Config& config, const PillarBenchOptions& options,
                                   const std::function<void()>& tick) {
  if (options.points < 1) throw_bad_input("--points: expected a positive count, got " + std::to_string(options.points));
  if (options.threads < 1) throw_bad_input("--threads: expected a positive count, got " + std::to_string(options.threads));
  if (options.repeats < 1) throw_bad_input("--repeats: expected a positive count, got " + std::to_string(options.repeats));
  auto device = parse_device(options.device);
  int threads_before = at::get_num_threads();
  at::set_num_threads(options.threads);
  Pillariser pillariser(config.lidar);
  auto cloud = synthetic_cloud(config.lidar, options.points, options.seed);
  PillarBenchResult r;
  r.points = options.points;
  Timer cpu_timer{false, tick};
  Pillars pillars;
  r.cpu_ms_median = cpu_timer.median_ms(options.repeats, [&] { pillars = pillariser.run_cpu(cloud); });
  r.cpu_thread_ms_median = cpu_timer.last_thread_cpu_ms;
  r.pillars = pillars.coords.size(0);
  r.stats = pillars.stats;
  Timer device_timer{device.is_cuda(), tick};
  auto on_device = cloud.to(device);
  r.tensor_ms_median = device_timer.median_ms(options.repeats, [&] { pillariser.run_tensor(on_device); });
  if (options.reference) {
    r.reference_ms_median = cpu_timer.median_ms(3, [&] { pillarise_reference(pillariser.grid(), cloud); });
    r.reference_thread_ms_median = cpu_timer.last_thread_cpu_ms;
  }
  if (options.encoder) bench_model(config, options, pillariser, cloud, device_timer, r);
  at::set_num_threads(threads_before);
  return r;
}

}  // namespace sensvla::lidar

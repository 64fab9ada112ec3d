// Benchmark: the runtime's per-tick overhead without the model (SPEC §10,
// issue target: <= 1 ms p99 on one core), pinned to one CPU.
//
// A 25 Hz loop in simulated time feeds the controller the messages of the
// `paper` sensor set at SPEC §2 rates (two 640x480 cameras at 15 Hz, two
// 64x1024-point lidars at 10 Hz, three IMUs at 100 Hz, odometry and joints
// at 25 Hz) and a chunk every 3 ticks (120 ms latency); each tick is timed
// from its first message to its command and inference request:
//
//   core            on_message for the tick's summaries + tick + fill_request
//                   (executor, watchdog, limits, status, rtc prefix)
//   with summaries  the same plus building each summary from its payload
//                   (black scan and hash of every frame, finite-point count
//                   and hash of every sweep, IMU/odometry/joint checks)
//
// each as thread CPU time (the overhead itself; the target is judged on it)
// and as wall time (which on a shared machine also holds other processes'
// time slices; the load average is printed beside it).
//
// A fault schedule (a black camera, a sparse lidar, an inference stall)
// takes every run through each mode. Observation assembly (the dataset
// pipeline's code, next session) is not in these figures.
//
//   bench_runtime [--ticks N] [--cpu C] [--json]
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/splitmix.h"
#include "runtime/controller.h"

namespace {

using namespace sensvla;
using namespace sensvla::runtime;

constexpr int64_t kTick = 40'000'000;
constexpr int kWidth = 640, kHeight = 480, kPoints = 64 * 1024, kPointStep = 24;

int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// CPU time of this thread: the overhead itself, without the time the
// scheduler gave other processes on a shared machine.
int64_t cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1'000'000'000LL + ts.tv_nsec;
}

std::string load_average() {
  char buf[64] = "";
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fgets(buf, sizeof(buf), f) == nullptr) buf[0] = '\0';
    std::fclose(f);
  }
  std::string s(buf);
  return s.substr(0, s.find(' '));
}

struct Quantiles {
  double p50 = 0, p99 = 0, max = 0;  // microseconds
};

Quantiles quantiles(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - 1)]; };
  return {at(0.5), at(0.99), v.back()};
}

// Payloads that change every message (sensor noise), as healthy data does.
struct Payloads {
  std::vector<uint8_t> image = std::vector<uint8_t>(static_cast<size_t>(kWidth * kHeight * 3));
  std::vector<uint8_t> cloud = std::vector<uint8_t>(static_cast<size_t>(kPoints * kPointStep));
  uint64_t state = 1;
  Payloads() {
    for (auto& b : image) b = static_cast<uint8_t>(60 + ((state = splitmix64(state)) & 63));
    for (int i = 0; i < kPoints; ++i) {
      const float xyz[3] = {static_cast<float>(i % 97), static_cast<float>(i % 31), 1.0f};
      std::memcpy(cloud.data() + static_cast<size_t>(i) * kPointStep, xyz, sizeof(xyz));
    }
  }
  void perturb() {  // a few noisy bytes spread over each buffer
    for (int k = 0; k < 64; ++k) {
      state = splitmix64(state);
      image[state % image.size()] ^= 1;
      cloud[(state >> 20) % cloud.size()] ^= 1;
    }
  }
};

struct Result {
  Quantiles core, with_summaries;          // wall time
  Quantiles core_cpu, with_summaries_cpu;  // thread CPU time
  int64_t chunks = 0;
  std::array<int64_t, kModeCount> mode_ticks{};
};

// Messages due in (t - tick, t] for a stream with the given period and offset.
int due(int64_t t, int64_t period, int64_t offset) {
  auto count = [&](int64_t x) { return x < offset ? 0 : static_cast<int>((x - offset) / period + 1); };
  return count(t) - count(t - kTick);
}

Result run(ExecutorKind kind, int ticks) {
  ControllerConfig config;
  config.executor.kind = kind;
  Controller controller(config);
  Payloads payloads;
  InferenceRequest request;
  Chunk chunk;
  std::vector<MessageSummary> batch;
  batch.reserve(64);
  std::vector<double> core, full, core_cpu, full_cpu;
  for (auto* v : {&core, &full, &core_cpu, &full_cpu}) v->reserve(static_cast<size_t>(ticks));
  Result result;
  double vx = 0;
  for (int tick = 0; tick < ticks; ++tick) {
    const int64_t now = tick * kTick;
    const int phase = tick % 1000;  // 40 s: black rear camera, sparse lidar, stalled inference
    const bool black = phase >= 200 && phase < 300, sparse = phase >= 400 && phase < 500;
    const bool stall = phase >= 600 && phase < 700;
    payloads.perturb();

    const int64_t c0 = cpu_ns(), t0 = wall_ns();
    batch.clear();
    for (StreamId cam : {StreamId::CameraFront, StreamId::CameraRear}) {
      for (int i = due(now, 66'666'667, cam == StreamId::CameraFront ? 3'000'000 : 11'000'000); i > 0; --i) {
        MessageSummary m = camera_summary(cam, now, payloads.image.data(), kHeight, kWidth, kWidth * 3);
        m.black = m.black || (black && cam == StreamId::CameraRear);
        batch.push_back(m);
      }
    }
    for (StreamId lidar : {StreamId::LidarFront, StreamId::LidarRear}) {
      for (int i = due(now, 100'000'000, lidar == StreamId::LidarFront ? 7'000'000 : 57'000'000); i > 0; --i) {
        const size_t points = sparse ? kPoints / 20 : kPoints;
        batch.push_back(lidar_summary(lidar, now, payloads.cloud.data(), points, kPointStep, 0));
      }
    }
    double values[10] = {0.01 * tick, 0.2, 9.8, 0.01, 0.02, 0.03, 0, 0, 0, 1};
    for (StreamId imu : {StreamId::ImuFront, StreamId::ImuRear, StreamId::ImuCab}) {
      for (int i = due(now, 10'000'000, 1'000'000 + stream_index(imu) * 1'000'000); i > 0; --i) {
        values[6] += 1e-3;
        batch.push_back(numeric_summary(imu, now, values, 10, false));
      }
    }
    MessageSummary odom = numeric_summary(StreamId::Odom, now, values, 10, std::abs(vx) < 0.05);
    odom.vx = vx;
    batch.push_back(odom);
    batch.push_back(numeric_summary(StreamId::Joints, now, values, 3, std::abs(vx) < 0.05));
    const int64_t c1 = cpu_ns(), t1 = wall_ns();

    for (const MessageSummary& m : batch) controller.on_message(m);
    if (tick % 3 == 0 && !stall) {
      chunk.obs_stamp_ns = now - 3 * kTick;
      for (int k = 0; k < chunk.steps; ++k) {
        chunk.actions[static_cast<size_t>(k)] = {2.0, 0.2 * std::sin(0.01 * tick), 0.4 * k, 0.01 * k, 0.1, -0.1};
      }
      (void)controller.on_chunk(chunk);  // the inference thread's call, here inline
    }
    const TickOutput out = controller.tick(now);
    controller.fill_request(now, &request);
    const int64_t t2 = wall_ns(), c2 = cpu_ns();

    vx = out.command.vx;
    ++result.mode_ticks[static_cast<size_t>(out.mode)];
    if (tick >= 50) {  // warm-up
      core.push_back(static_cast<double>(t2 - t1) * 1e-3);
      full.push_back(static_cast<double>(t2 - t0) * 1e-3);
      core_cpu.push_back(static_cast<double>(c2 - c1) * 1e-3);
      full_cpu.push_back(static_cast<double>(c2 - c0) * 1e-3);
    }
  }
  result.core = quantiles(core);
  result.with_summaries = quantiles(full);
  result.core_cpu = quantiles(core_cpu);
  result.with_summaries_cpu = quantiles(full_cpu);
  result.chunks = controller.status().chunks;
  return result;
}

nlohmann::json to_json(const Quantiles& q) { return {{"p50", q.p50}, {"p99", q.p99}, {"max", q.max}}; }

}  // namespace

int main(int argc, char** argv) {
  int ticks = 25'000, cpu = 0;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json") {
      json = true;
    } else if (a == "--ticks" && i + 1 < argc) {
      ticks = std::atoi(argv[++i]);
    } else if (a == "--cpu" && i + 1 < argc) {
      cpu = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr, "bench_runtime: unknown argument '%s' (expected --ticks N, --cpu C, --json)\n", a.c_str());
      return 2;
    }
  }
  if (ticks < 100) {
    std::fprintf(stderr, "bench_runtime: --ticks must be at least 100, got %d\n", ticks);
    return 2;
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  const bool pinned = sched_setaffinity(0, sizeof(set), &set) == 0;

  constexpr double kTargetUs = 1000;  // SPEC §10 / issue 31: <= 1 ms p99 per tick
  const std::string load_before = load_average();
  nlohmann::json doc = {{"benchmark", "runtime_tick"},
                        {"ticks", ticks},
                        {"cpu", pinned ? cpu : -1},
                        {"target_p99_us", kTargetUs},
                        {"sensors", "paper: 2x 640x480 @15 Hz, 2x 65536 pt @10 Hz, 3 IMU @100 Hz, odom, joints"},
                        {"load_average_1min", load_before}};
  bool pass = true;
  if (!json) {
    std::printf("runtime tick overhead, %d ticks (%.0f s simulated), %s, load average %s\n", ticks, ticks * 0.04,
                pinned ? ("pinned to cpu " + std::to_string(cpu)).c_str() : "not pinned", load_before.c_str());
    std::printf("%-9s %-15s %26s %26s\n", "executor", "timer", "core p50 / p99 / max (us)",
                "+summaries p50 / p99 / max");
  }
  for (ExecutorKind kind : {ExecutorKind::Receding, ExecutorKind::Ensemble, ExecutorKind::Rtc}) {
    const Result r = run(kind, ticks);
    // The target is judged on CPU time: wall-time tails on a shared machine
    // are other processes' time slices, not the runtime's.
    pass = pass && r.with_summaries_cpu.p99 <= kTargetUs;
    nlohmann::json modes;
    for (int m = 0; m < kModeCount; ++m) modes[mode_name(static_cast<Mode>(m))] = r.mode_ticks[static_cast<size_t>(m)];
    doc["executors"][executor_kind_name(kind)] = {{"core_us", to_json(r.core)},
                                                  {"with_summaries_us", to_json(r.with_summaries)},
                                                  {"core_cpu_us", to_json(r.core_cpu)},
                                                  {"with_summaries_cpu_us", to_json(r.with_summaries_cpu)},
                                                  {"chunks", r.chunks},
                                                  {"mode_ticks", modes}};
    if (!json) {
      auto row = [&](const char* timer, const Quantiles& c, const Quantiles& f) {
        std::printf("%-9s %-15s %8.2f / %7.2f / %7.1f %8.1f / %7.1f / %7.1f\n", executor_kind_name(kind), timer, c.p50,
                    c.p99, c.max, f.p50, f.p99, f.max);
      };
      row("thread cpu", r.core_cpu, r.with_summaries_cpu);
      row("wall", r.core, r.with_summaries);
    }
  }
  doc["pass"] = pass;
  if (json) {
    std::printf("%s\n", doc.dump(2).c_str());
  } else {
    std::printf("target: p99 <= %.0f us per tick with summaries (thread CPU time): %s\n", kTargetUs,
                pass ? "met" : "MISSED");
  }
  return 0;
}

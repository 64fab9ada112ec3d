// Benchmark: the closed loop of `sensvla drive` (docs/closed_loop.md).
//
//   simulator        simulate_sequence alone (the scripted operator, no
//                    runtime), the reference for the loop's speed
//   drive expert     the same scenario and seed driven through the runtime
//                    (summaries, live recording, watchdog, executor) by the
//                    expert source, plus the expert reference run drive makes
//   drive model      the same with a tiny checkpoint (a random one unless
//                    --checkpoint is given) computing every chunk
//
// Figures: simulated seconds per wall second and per CPU second of the
// loop's thread, the CPU split (runtime / chunk computation / simulator),
// and the runtime's per-tick CPU cost p50/p99 against the 1 ms target.
//
//   bench_closed_loop [--duration S] [--scenario loading|driving] [--checkpoint DIR] [--json]
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "closed_loop/drive.h"
#include "core/build_paths.h"
#include "core/config.h"
#include "core/norm_stats.h"
#include "lidar/encoder.h"
#include "lidar/encoder_io.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "sim/simulator.h"
#include "vlm/random_checkpoint.h"

namespace {

using namespace sensvla;

double cpu_s() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double wall_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// Statistics a checkpoint needs: unit scales, so a random model's chunks stay in range.
NormStats unit_stats() {
  NormStats st;
  auto fill = [](ComponentStats& s, int n) {
    for (int i = 0; i < n; ++i) {
      s.names.push_back("c" + std::to_string(i));
      s.mean.push_back(0), s.std.push_back(1), s.min.push_back(-10), s.max.push_back(10), s.q01.push_back(-5),
          s.q99.push_back(5);
    }
    s.count = 100;
  };
  fill(st.state, kStateDim);
  for (int i = 0; i < kStateDim; ++i) st.state.names[i] = kStateNames[i];
  fill(st.action, kActionDim);
  for (int i = 0; i < kActionDim; ++i) st.action.names[i] = kActionNames[i];
  return st;
}

// A random tiny sensVLA checkpoint (configs/tiny.toml, random Qwen3-VL with the real tokenizer).
std::string random_checkpoint(const std::string& dir) {
  vlm::RandomCheckpointOptions vo;
  vo.tokenizer_json = build_paths::qwen3_tokenizer_json();
  Config config = load_config(build_paths::source_path("configs/tiny.toml"));
  config.vlm.checkpoint = dir + "/vlm";
  vlm::write_random_checkpoint(config.vlm.checkpoint, vlm::tiny_qwen3vl_config(config.vlm.n_layers), vo);
  torch::manual_seed(3);
  lidar::PointPillarsEncoder encoder(config.lidar);
  lidar::save_encoder(*encoder, config, dir + "/bev");
  auto model = policy::build_policy_model(config, policy::ModelKind::SensVLA, torch::kCPU, "", dir + "/bev");
  policy::save_policy_checkpoint(model, unit_stats(), dir + "/ckpt");
  return dir + "/ckpt";
}

nlohmann::json loop_row(const std::string& name, const loop::DriveResult& r, double wall, double sim_s) {
  const auto& e = r.episodes.at(0);
  const double cpu = e.cpu.runtime_s + e.cpu.inference_s + e.cpu.simulator_s;
  std::printf("%-14s %6.1f sim-s/wall-s  %6.1f sim-s/CPU-s  CPU: runtime %.2f s, chunks %.2f s, simulator %.2f s  "
              "runtime per tick p50 %.0f us, p99 %.0f us (%.2f x the 1 ms target)\n",
              name.c_str(), sim_s / wall, sim_s / cpu, e.cpu.runtime_s, e.cpu.inference_s, e.cpu.simulator_s,
              e.cpu.tick_p50_us, e.cpu.tick_p99_us, e.cpu.tick_p99_us / 1000.0);
  return {{"sim_per_wall", sim_s / wall}, {"sim_per_cpu", sim_s / cpu},     {"runtime_cpu_s", e.cpu.runtime_s},
          {"inference_cpu_s", e.cpu.inference_s}, {"simulator_cpu_s", e.cpu.simulator_s},
          {"tick_p50_us", e.cpu.tick_p50_us}, {"tick_p99_us", e.cpu.tick_p99_us}, {"chunks", e.chunks},
          {"compute_ms_p50", e.compute_p50_ms}};
}

}  // namespace

int main(int argc, char** argv) {
  double duration = 30;
  std::string scenario = "loading", checkpoint;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--duration" && i + 1 < argc) duration = std::atof(argv[++i]);
    else if (a == "--scenario" && i + 1 < argc) scenario = argv[++i];
    else if (a == "--checkpoint" && i + 1 < argc) checkpoint = argv[++i];
    else if (a == "--json") json = true;
    else {
      std::fprintf(stderr, "usage: bench_closed_loop [--duration S] [--scenario loading|driving] [--checkpoint DIR] [--json]\n");
      return 2;
    }
  }
  const auto tmp = std::filesystem::temp_directory_path() / ("bench_closed_loop_" + std::to_string(::getpid()));
  std::filesystem::create_directories(tmp);
  nlohmann::json doc = {{"duration_s", duration}, {"scenario", scenario}};
  try {
    sim::SimOptions so;
    so.scenario = scenario, so.duration_s = duration, so.seed = 7, so.faults = false, so.write_bev = false;
    double w0 = wall_s(), c0 = cpu_s();
    sim::simulate_sequence(so, 0, (tmp / "sim.mcap").string());
    const double sim_wall = wall_s() - w0, sim_cpu = cpu_s() - c0;
    std::printf("%-14s %6.1f sim-s/wall-s  %6.1f sim-s/CPU-s\n", "simulator", duration / sim_wall, duration / sim_cpu);
    doc["simulator"] = {{"sim_per_wall", duration / sim_wall}, {"sim_per_cpu", duration / sim_cpu}};

    loop::DriveOptions o;
    o.policy = "expert", o.scenario = scenario, o.duration_s = duration, o.seed = 7;
    w0 = wall_s();
    const auto expert = loop::drive(o);
    // drive also runs the expert reference (one more simulation) per episode.
    doc["drive_expert"] = loop_row("drive expert", expert, wall_s() - w0, duration);
    doc["drive_expert"]["ratio_to_simulator"] = doc["drive_expert"]["sim_per_wall"].get<double>() / (duration / sim_wall);

    o.policy = checkpoint.empty() ? random_checkpoint((tmp / "model").string()) : checkpoint;
    w0 = wall_s();
    const auto model = loop::drive(o);
    doc["drive_model"] = loop_row("drive " + model.policy_name, model, wall_s() - w0, duration);
    doc["drive_model"]["policy"] = model.policy_name;
    doc["drive_model"]["ratio_to_simulator"] = doc["drive_model"]["sim_per_wall"].get<double>() / (duration / sim_wall);
    std::printf("ratios to the simulator alone: expert loop %.2f x, model loop %.2f x (wall)\n",
                doc["drive_expert"]["ratio_to_simulator"].get<double>(), doc["drive_model"]["ratio_to_simulator"].get<double>());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_closed_loop: %s\n", e.what());
    std::filesystem::remove_all(tmp);
    return 1;
  }
  std::filesystem::remove_all(tmp);
  if (json) std::printf("%s\n", doc.dump(2).c_str());
  return 0;
}

// Simulator throughput: simulated seconds per wall second on ONE core for
// the demo and paper presets, loading and driving, with the per-stage split
// (world step incl. operator and the small streams' messages, lidar,
// cameras + JPEG, BEV ground truth, recording = the sensor messages' CDR
// encode + MCAP/zstd write). Reference measured in the same
// run: the lidar's culled ray cast against testing every object
// (World::raycast_all), in rays per second. Before and after the runs it
// also times a dependent add chain (one add a clock cycle on an idle
// out-of-order core) as a record of the machine's state. On the shared
// dev VM that rate swung 2x within seconds and did not track the
// simulator's speed (docs/benchmarks.md, "Eleventh pass"), so no figure
// is derived from it.
//   bench_sim [--duration S] [--paper-duration S] [--preset demo|paper|all] [--scenario loading|driving|all] [--repeat N] [--json]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/scene.h"
#include "sim/camera.h"
#include "sim/sensors.h"
#include "sim/simulator.h"

using namespace sensvla::sim;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
// CPU time of this thread: on a shared machine wall time also counts the
// time other processes held the core, CPU time does not.
double thread_cpu() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// Dependent 64-bit adds per nanosecond of this thread's CPU time (the
// empty asm keeps the compiler from folding the chain): the median of
// five 0.1 s rounds.
double chain_adds_per_ns() {
  constexpr long kAdds = 100'000'000;
  std::vector<double> rounds;
  for (int round = 0; round < 5; ++round) {
    uint64_t a = round;
    const double c0 = thread_cpu();
    for (long i = 0; i < kAdds; ++i) {
      a += static_cast<uint64_t>(i);
      __asm__ volatile("" : "+r"(a));
    }
    const double s = thread_cpu() - c0;
    if (a == 1) std::printf(" ");  // keeps a live
    rounds.push_back(kAdds / s / 1e9);
  }
  std::sort(rounds.begin(), rounds.end());
  return rounds[rounds.size() / 2];
}

// One sequence, `repeat` times; the run with the least CPU time is
// reported (the VM's speed swings with its neighbours, and a run can only
// be slowed by them), with the spread of all runs.
nlohmann::json run_one(const std::string& preset, const std::string& scenario, double duration, int repeat, bool print) {
  SimOptions o;
  o.preset = preset_by_name(preset);
  o.scenario = scenario, o.duration_s = duration, o.seed = 1;
  const std::string path = (std::filesystem::temp_directory_path() / ("bench_sim_" + preset + ".mcap")).string();
  SequenceResult r;
  double wall = 0, cpu = 0, slowest = 0;
  for (int k = 0; k < repeat; ++k) {
    const double t0 = now(), c0 = thread_cpu();
    SequenceResult run = simulate_sequence(o, 0, path);
    const double run_wall = now() - t0, run_cpu = thread_cpu() - c0;
    std::filesystem::remove(path);
    slowest = std::max(slowest, run_cpu);
    if (k == 0 || run_cpu < cpu) r = run, wall = run_wall, cpu = run_cpu;
  }
  const StageTimes& s = r.times;
  const double other = cpu - s.world - s.lidar - s.cameras - s.bev - s.recording;  // scene generation, setup
  if (print) {
    std::printf("%-6s %-8s %6.0f sim-s in %7.2f s wall, %7.2f s cpu: %6.2fx real time per core (%.2fx by wall) | CPU ms per sim-s: world %5.1f, lidar %6.1f, "
                "cameras+jpeg %6.1f, bev %5.1f, recording %5.1f, other %4.1f | %.1f MB/sim-s\n",
                preset.c_str(), scenario.c_str(), duration, wall, cpu, duration / cpu, duration / wall, 1e3 * s.world / duration,
                1e3 * s.lidar / duration, 1e3 * s.cameras / duration, 1e3 * s.bev / duration,
                1e3 * s.recording / duration, 1e3 * other / duration, r.bytes / 1e6 / duration);
    if (repeat > 1) std::printf("       (fastest of %d runs; slowest %.2fx)\n", repeat, duration / slowest);
  }
  return {{"preset", preset}, {"scenario", scenario}, {"sim_s", duration}, {"wall_s", wall},
          {"cpu_s", cpu}, {"realtime_factor_cpu", duration / cpu}, {"realtime_factor_wall", duration / wall}, {"world_s", s.world}, {"lidar_s", s.lidar},
          {"cameras_s", s.cameras}, {"bev_s", s.bev}, {"recording_s", s.recording}, {"bytes", r.bytes},
          {"runs", repeat}, {"slowest_realtime_factor_cpu", duration / slowest}};
}

// Rays per second of the culled path and of the test-every-object reference.
nlohmann::json ray_reference(bool print) {
  Rng rng(5);
  Scene scene = make_loading_scene(rng);
  const World& w = scene.world;
  const Vec3 o{scene.start_x, scene.start_y, w.surface_height(scene.start_x, scene.start_y) + 3.6};
  const RayContext ctx = w.prepare(o, 80, 0);
  std::vector<Vec3> dirs;
  for (int i = 0; i < 200000; ++i) {
    const double el = (-15 + 30 * (i % 16) / 15.0) * M_PI / 180, az = 2 * M_PI * (i / 16) / 512.0;
    dirs.push_back({std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)});
  }
  double checksum = 0;
  Hit h;
  double t0 = now();
  for (const Vec3& d : dirs) checksum += w.raycast(ctx, o, d, 80, &h) ? h.t : 0;
  const double fast = dirs.size() / (now() - t0);
  t0 = now();
  for (const Vec3& d : dirs) checksum -= w.raycast_all(o, d, 80, &h) ? h.t : 0;
  const double naive = dirs.size() / (now() - t0);
  if (print) {
    std::printf("lidar rays (loading scene, %zu objects): culled %.2f Mrays/s, test-every-object reference %.2f "
                "Mrays/s (%.2fx), checksum %.3g\n",
                w.boxes.size() + w.spheres.size() + w.cylinders.size(), fast / 1e6, naive / 1e6, fast / naive, checksum);
  }
  return {{"culled_rays_per_s", fast}, {"reference_rays_per_s", naive}, {"speedup", fast / naive}};
}

// The cameras' lattice renderer against the exact per-pixel cast, on the
// demo front camera at eight headings from the start of a loading and a
// tunnel scene (noise off, so the images differ only where the hits do).
nlohmann::json camera_reference(bool print) {
  nlohmann::json out = nlohmann::json::array();
  for (Scenario sc : {Scenario::Loading, Scenario::Driving}) {
    Rng rng(7);
    const Scene scene = make_scene(sc, rng, 60);
    const World& w = scene.world;
    double t_fast = 0, t_exact = 0, diff = 0, off = 0, casts = 0, pixels = 0;
    std::vector<uint8_t> a, b;
    for (const CameraView& v : camera_check_views(w, scene.start_x, scene.start_y, scene.start_yaw)) {
      constexpr int kReps = 5;
      int n_cast = 0;
      Rng r1(1), r2(1);
      double t0 = thread_cpu();
      for (int i = 0; i < kReps; ++i) render_camera(v.spec, v.world_from_optical, w, v.lights, 0, r1, &a, &n_cast);
      t_fast += thread_cpu() - t0;
      t0 = thread_cpu();
      for (int i = 0; i < kReps; ++i) render_camera_exact(v.spec, v.world_from_optical, w, v.lights, 0, r2, &b);
      t_exact += thread_cpu() - t0;
      const ImageDifference d = image_difference(a, b, 8);
      casts += n_cast, diff += d.mean / 8, off += d.share_above / 8, pixels += a.size() / 3.0;
    }
    const double frames = 8 * 5;
    nlohmann::json j = {{"scene", scenario_name(sc)}, {"lattice_us_per_frame", 1e6 * t_fast / frames},
                        {"exact_us_per_frame", 1e6 * t_exact / frames}, {"speedup", t_exact / t_fast},
                        {"cast_share", casts / pixels}, {"mean_abs_diff", diff},
                        {"share_off_by_more_than_8", off}};
    if (print)
      std::printf("camera %-8s (demo front, 8 headings): lattice %6.0f us/frame, exact per-pixel reference %6.0f us/frame (%.2fx); "
                  "%.1f%% of pixels cast; |lattice - exact| mean %.2f levels, %.2f%% of pixels off by > 8\n",
                  scenario_name(sc), 1e6 * t_fast / frames, 1e6 * t_exact / frames, t_exact / t_fast,
                  100 * casts / pixels, diff, 100.0 * off);
    out.push_back(j);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  double duration = 60, paper_duration = 10;
  bool json = false;
  int repeat = 1;
  std::string only = "all";        // --preset: run one preset's two scenarios (profiling)
  std::string only_scenario = "all";  // --scenario: one scenario of each preset run
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--duration") && i + 1 < argc) duration = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--paper-duration") && i + 1 < argc) paper_duration = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--preset") && i + 1 < argc) only = argv[++i];
    else if (!std::strcmp(argv[i], "--scenario") && i + 1 < argc) only_scenario = argv[++i];
    else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--json")) json = true;
    else {
      std::fprintf(stderr, "usage: bench_sim [--duration S] [--paper-duration S] [--preset demo|paper|all] [--scenario loading|driving|all] [--repeat N] [--json]\n");
      return 2;
    }
  }
  nlohmann::json doc = {{"runs", nlohmann::json::array()}};
  if (!json)
    std::printf("one core (single thread), seed 1; target: demo >= 20x real time; simulator library %s\n",
                sensvla::sim::profile_guided_build() ? "profile-guided (SENSVLA_SIM_PGO)" : "without a profile");
  doc["sim_profile_guided"] = sensvla::sim::profile_guided_build();
  if (only != "all" && only != "demo" && only != "paper") {
    std::fprintf(stderr, "bench_sim: --preset: expected demo, paper or all, got '%s'\n", only.c_str());
    return 2;
  }
  if (only_scenario != "all" && only_scenario != "loading" && only_scenario != "driving") {
    std::fprintf(stderr, "bench_sim: --scenario: expected loading, driving or all, got '%s'\n", only_scenario.c_str());
    return 2;
  }
  const double chain_before = chain_adds_per_ns();  // after the checks: bad input exits at once
  auto wanted = [&](const char* sc) { return only_scenario == "all" || only_scenario == sc; };
  for (const char* sc : {"loading", "driving"})
    if (only != "paper" && wanted(sc)) doc["runs"].push_back(run_one("demo", sc, duration, repeat, !json));
  for (const char* sc : {"loading", "driving"})
    if (only != "demo" && wanted(sc)) doc["runs"].push_back(run_one("paper", sc, paper_duration, repeat, !json));
  const double chain_after = chain_adds_per_ns();
  doc["chain_adds_per_ns_before"] = chain_before, doc["chain_adds_per_ns_after"] = chain_after;
  if (!json) std::printf("dependent add chain (machine state): %.2f adds/ns before the runs, %.2f after\n", chain_before, chain_after);
  doc["rays"] = ray_reference(!json);
  doc["cameras"] = camera_reference(!json);
  if (json) std::printf("%s\n", doc.dump(2).c_str());
  return 0;
}

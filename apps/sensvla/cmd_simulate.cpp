// `sensvla simulate --out DIR --sequences N --seed S [--preset demo|paper]
// [--scenario loading|driving|mixed] [--duration SECONDS] [--jobs N]
// [--camera-labels]`:
// records a simulated dataset, one MCAP per sequence (SPEC §2), with a
// progress bar in simulated seconds. Same seed and preset give
// byte-identical files for any --jobs.
#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/progress.h"
#include "core/timer.h"
#include "sim/simulator.h"

namespace sensvla::cli {
namespace {

struct SimulateArgs {
  std::string out, preset = "demo", scenario = "mixed";
  int sequences = 1, jobs = 1;
  uint64_t seed = 0;
  double duration = 60;
  bool no_faults = false, camera_labels = false, json = false, quiet = false;
};

nlohmann::json to_json(const sim::SequenceResult& r) {
  return {{"index", r.index},
          {"path", r.path},
          {"scenario", r.scenario},
          {"start_ns", r.start_ns},
          {"messages", r.messages},
          {"bytes", r.bytes},
          {"dropped", r.dropped},
          {"suppressed_by_outage", r.suppressed},
          {"outage", r.outage},
          {"missing_calibration", r.missing_calibration},
          {"loading_cycles", r.loading_cycles},
          {"dumped_m3", r.dumped_m3},
          {"tunnel_progress_m", r.tunnel_progress_m},
          {"collision", r.collision}};
}

void simulate(const SimulateArgs& a) {
  sim::SimOptions o;
  o.preset = sim::preset_by_name(a.preset);
  o.scenario = a.scenario, o.duration_s = a.duration, o.seed = a.seed, o.faults = !a.no_faults;
  o.camera_labels = a.camera_labels;
  sim::validate(o);
  ProgressOptions po;
  po.unit = "sim-s";
  po.quiet = a.quiet;
  Progress bar("simulate", static_cast<int64_t>(a.sequences * a.duration), po);
  Stopwatch watch;
  auto results = sim::simulate_dataset(o, a.out, a.sequences, a.jobs,
                                       [&](double s) { bar.advance(static_cast<int64_t>(s)); });
  bar.finish();
  const double wall = watch.seconds();
  uint64_t bytes = 0, messages = 0;
  for (const auto& r : results) bytes += r.bytes, messages += r.messages;
  if (a.json) {
    nlohmann::json doc = {{"out", a.out},       {"preset", a.preset},   {"seed", a.seed},
                          {"sequences", a.sequences}, {"duration_s", a.duration}, {"jobs", a.jobs},
                          {"messages", messages},     {"bytes", bytes},          {"wall_s", wall},
                          {"files", nlohmann::json::array()}};
    for (const auto& r : results) doc["files"].push_back(to_json(r));
    std::printf("%s\n", doc.dump(2).c_str());
    return;
  }
  for (const auto& r : results) {
    std::printf("%s: %s, %llu messages, %.1f MB%s%s%s\n", r.path.c_str(), r.scenario.c_str(),
                static_cast<unsigned long long>(r.messages), r.bytes / 1e6,
                r.outage.empty() ? "" : (", outage " + r.outage).c_str(),
                r.missing_calibration.empty() ? "" : (", missing " + r.missing_calibration).c_str(),
                r.collision ? ", COLLISION" : "");
  }
  std::printf("%d sequences x %.0f s in %.1f s wall (%.1fx real time with %d job(s))\n", a.sequences, a.duration,
              wall, a.sequences * a.duration / wall, a.jobs);
}

void setup(CLI::App& root) {
  auto* cmd = root.add_subcommand("simulate", "Record a simulated wheel-loader dataset (one MCAP per sequence)");
  auto a = std::make_shared<SimulateArgs>();
  cmd->add_option("--out", a->out, "output directory")->required();
  cmd->add_option("--sequences", a->sequences, "number of sequences")->default_val(1);
  cmd->add_option("--seed", a->seed, "dataset seed")->default_val(0);
  cmd->add_option("--preset", a->preset, "sensor preset: demo or paper")->default_val("demo");
  cmd->add_option("--scenario", a->scenario, "loading, driving or mixed")->default_val("mixed");
  cmd->add_option("--duration", a->duration, "seconds per sequence")->default_val(60);
  cmd->add_option("--jobs", a->jobs, "sequences simulated in parallel")->default_val(1);
  cmd->add_flag("--no-faults", a->no_faults, "no outages, missing calibration, jitter or drops");
  cmd->add_flag("--camera-labels", a->camera_labels,
                 "record per-pixel class and depth of each camera frame (/ground_truth/camera_*/labels)");
  cmd->add_flag("--quiet", a->quiet, "no progress bar");
  cmd->add_flag("--json", a->json, "print one JSON document on stdout");
  cmd->callback([a] { simulate(*a); });
}

}  // namespace

SENSVLA_COMMAND("simulate", setup);

}  // namespace sensvla::cli

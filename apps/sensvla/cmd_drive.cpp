// `sensvla drive --policy CHECKPOINT_DIR|expert|zero --scenario loading|driving
// --episodes N --seed S [--duration SEC] [--faults SPEC]
// [--executor receding|ensemble|rtc] [--latency fixed:MS|measured]
// [--out DIR] [--json]`: the closed loop of SPEC §10 in the simulator
// (src/closed_loop/episode.h). With --out, each episode's MCAP (what the
// runtime saw and did), closed_loop.json, report.md and the pictures are
// written there; --json prints closed_loop.json on stdout.
#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "closed_loop/drive.h"
#include "closed_loop/report.h"
#include "command.h"
#include "core/device.h"
#include "core/progress.h"
#include "runtime/executor.h"

namespace sensvla::cli {
namespace {

struct DriveArgs {
  loop::DriveOptions options;
  std::string executor = "receding", latency = "fixed:120";
  bool json = false, quiet = false;
};

void run(DriveArgs& a) {
  loop::DriveOptions& o = a.options;
  o.executor = runtime::parse_executor_kind(a.executor);
  o.latency = loop::LatencyModel::parse(a.latency);
  parse_device(o.device, "--device");
  loop::validate(o);
  ProgressOptions po;
  po.unit = "sim-s";
  po.quiet = a.quiet;
  Progress bar("drive", static_cast<int64_t>(o.episodes * o.duration_s), po);
  const loop::DriveResult r = loop::drive(o, [&](double s) { bar.advance(static_cast<int64_t>(s + 0.5)); });
  bar.finish();
  if (!o.out_dir.empty()) loop::write_drive_outputs(r, o.out_dir);
  const nlohmann::json doc = loop::closed_loop_json(r);
  if (a.json) {
    std::printf("%s\n", doc.dump(2).c_str());
    return;
  }
  const auto& s = doc["summary"];
  std::printf("%s, %s, %d episode(s): success %.0f %%, cycles %.2f, tunnel progress %.1f m, collisions %.2f, "
              "safety stops %.2f, deadline misses %.2f\n",
              r.policy_name.c_str(), o.scenario.c_str(), o.episodes, s["success_rate"].get<double>() * 100,
              s["cycles_mean"].get<double>(), s["tunnel_progress_m_mean"].get<double>(), s["collisions_mean"].get<double>(),
              s["safety_stops_mean"].get<double>(), s["deadline_misses_mean"].get<double>());
  if (!o.out_dir.empty()) std::printf("report: %s/report.md\n", o.out_dir.c_str());
}

void setup(CLI::App& root) {
  auto* cmd = root.add_subcommand("drive", "Closed loop: the runtime drives the simulated loader (SPEC §10)");
  auto a = std::make_shared<DriveArgs>();
  loop::DriveOptions& o = a->options;
  cmd->add_option("--policy", o.policy, "a checkpoint directory, expert (the scripted operator) or zero")->required();
  cmd->add_option("--scenario", o.scenario, "loading or driving")->default_val("loading");
  cmd->add_option("--episodes", o.episodes, "episodes; episode e simulates seed + e")->default_val(1);
  cmd->add_option("--seed", o.seed, "seed of the first episode")->default_val(0);
  cmd->add_option("--duration", o.duration_s, "seconds per episode")->default_val(60);
  cmd->add_option("--faults", o.faults, "fault spec TARGET:KIND@START[-END],... (SPEC §10)");
  cmd->add_option("--executor", a->executor, "receding, ensemble or rtc")->default_val("receding");
  cmd->add_option("--receding-steps", o.receding_steps, "receding: chunk steps executed before switching")->default_val(1);
  cmd->add_option("--latency", a->latency, "fixed:MS (simulated) or measured (wall time of each chunk)")
      ->default_val("fixed:120");
  cmd->add_option("--preset", o.preset, "sensor preset: demo or paper")->default_val("demo");
  cmd->add_option("--device", o.device, "cpu, cuda or cuda:N (checkpoint policies)")->default_val("cpu");
  cmd->add_option("--out", o.out_dir, "directory for the MCAPs, closed_loop.json, report.md and pictures");
  cmd->add_flag("--continue-without-camera", o.continue_without_camera,
                "a model without lidar keeps driving when a camera fails (default: it stops)");
  cmd->add_flag("--quiet", a->quiet, "no progress bar");
  cmd->add_flag("--json", a->json, "print closed_loop.json on stdout");
  cmd->callback([a] { run(*a); });
}

}  // namespace

SENSVLA_COMMAND("drive", setup);

}  // namespace sensvla::cli

// `sensvla serve (--checkpoint DIR | --policy expert|zero) [--domain N]
// [--transport T] [--executor receding|ensemble|rtc] [--receding-steps K]
// [--device cpu|cuda] [--duration S] [--json-status] [--json]`: the §10
// runtime as a live ROS 2 node (closed_loop/serve.h, docs/dds.md). Runs
// until SIGINT/SIGTERM (or --duration), then publishes a final stop command
// and prints its report (--json: one JSON document on stdout after the
// status lines).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "closed_loop/serve.h"
#include "command.h"
#include "core/error.h"
#include "dds/stop_signal.h"
#include "runtime/executor.h"

namespace sensvla::cli {
namespace {

struct Args {
  loop::ServeOptions serve;
  std::string checkpoint, policy, executor = "receding", transport = "default";
  bool json_status = false, json = false;
};

void print_summary(const loop::ServeReport& r) {
  std::printf("serve: %s on domain %d, %.1f s: %lld ticks (%lld late), %lld chunks, %lld deadline misses, "
              "%lld compute failures\n",
              r.policy.c_str(), r.domain, r.wall_s, static_cast<long long>(r.ticks), static_cast<long long>(r.late_ticks),
              static_cast<long long>(r.chunks), static_cast<long long>(r.deadline_misses),
              static_cast<long long>(r.compute_failures));
  std::printf("  messages %lld (malformed dropped %lld, undecodable %lld); tick jitter p50 %.2f ms, p99 %.2f ms; "
              "compute p50 %.2f ms; sensor to command p50 %.1f ms, p99 %.1f ms\n",
              static_cast<long long>(r.messages), static_cast<long long>(r.malformed),
              static_cast<long long>(r.undecodable), r.jitter_p50_ms, r.jitter_p99_ms, r.compute_p50_ms,
              r.sensor_to_command_p50_ms, r.sensor_to_command_p99_ms);
  for (const auto& [t, mode] : r.transitions) std::printf("  %.3f %s\n", t, mode.c_str());
}

void run(Args& a) {
  if (a.checkpoint.empty() == a.policy.empty()) throw_bad_input("serve: give one of --checkpoint DIR or --policy expert|zero");
  if (!a.policy.empty() && a.policy != "expert" && a.policy != "zero")
    throw_bad_input("serve: --policy must be expert or zero, got '" + a.policy + "' (a checkpoint is --checkpoint DIR)");
  if (!a.checkpoint.empty() && !std::filesystem::is_regular_file(a.checkpoint + "/state.json"))
    throw_bad_input("serve: --checkpoint " + a.checkpoint + ": expected a checkpoint directory with state.json");
  a.serve.policy = a.checkpoint.empty() ? a.policy : a.checkpoint;
  a.serve.executor = runtime::parse_executor_kind(a.executor);
  a.serve.participant.transport = dds::parse_transport(a.transport);
  a.serve.participant.name = "sensvla_serve";
  if (a.json_status)
    a.serve.on_status = [](const std::string& line) {
      std::printf("%s\n", line.c_str());
      std::fflush(stdout);
    };
  dds::StopOnSignal stop;
  a.serve.stop = &stop.flag();
  std::fprintf(stderr, "serve: %s on domain %d, starting\n", a.serve.policy.c_str(), dds::resolve_domain(a.serve.participant.domain));
  const loop::ServeReport report = loop::serve(a.serve);
  if (a.json) std::printf("%s\n", loop::to_json(report).c_str());
  else if (!a.json_status) print_summary(report);
}

void setup(CLI::App& root) {
  auto* cmd = root.add_subcommand("serve", "Run the policy as a live ROS 2 node on the DDS wire (SPEC §10, §11)");
  auto a = std::make_shared<Args>();
  auto* ck = cmd->add_option("--checkpoint", a->checkpoint, "checkpoint directory");
  auto* po = cmd->add_option("--policy", a->policy,
                             "zero (stand still) or expert (follows /ground_truth/expert_command from bridge --simulate)");
  ck->excludes(po);
  cmd->add_option("--domain", a->serve.participant.domain, "DDS domain id (default: $ROS_DOMAIN_ID or 0)");
  cmd->add_option("--transport", a->transport, "default (shared memory + UDPv4), loopback or loopback-shm")
      ->capture_default_str();
  cmd->add_option("--executor", a->executor, "receding, ensemble or rtc")->capture_default_str();
  cmd->add_option("--receding-steps", a->serve.receding_steps, "receding: chunk steps executed before switching")
      ->capture_default_str();
  cmd->add_option("--device", a->serve.device, "cpu, cuda or cuda:N (checkpoints)")->capture_default_str();
  cmd->add_option("--duration", a->serve.duration_s, "stop after S seconds (0: until SIGINT/SIGTERM)");
  cmd->add_flag("--continue-without-camera", a->serve.continue_without_camera,
                "a model without lidar keeps driving when a camera fails");
  cmd->add_flag("--json-status", a->json_status, "one JSON line on stdout per status change");
  cmd->add_flag("--json", a->json, "print the report as one JSON document on stdout at the end");
  cmd->callback([a] { run(*a); });
}

}  // namespace

SENSVLA_COMMAND("serve", setup);

}  // namespace sensvla::cli

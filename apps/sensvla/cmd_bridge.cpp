// `sensvla bridge --mcap FILE [--rate R] [--loop] [--duration S] [--topics T,...]
// [--restamp] [--domain N] [--transport T] [--wait-for-subscribers N] [--json]`:
// publishes a recording on the ROS 2 wire (SPEC §11) with its original
// timing scaled by R (dds/player.h), a progress line on stderr, and a
// summary: messages/s and MB/s published against the recording's own
// real-time rates. SIGINT/SIGTERM end it cleanly.
//
// `sensvla bridge --simulate --scenario loading|driving --seed S [--faults
// SPEC] [--duration S] [--wait-for-node S] [--domain N] [--json]`: the running
// simulator on the wire in real time, moved by the /vehicle/command it
// receives (closed_loop/sim_bridge.h); a summary at the end.
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

#include "closed_loop/sim_bridge.h"
#include "command.h"
#include "core/error.h"
#include "core/progress.h"
#include "dds/player.h"
#include "dds/stop_signal.h"

namespace sensvla::cli {
namespace {

struct Args {
  dds::PlayerOptions player;
  loop::SimBridgeOptions sim;
  bool sim_duration_given = false;
  std::string topics, transport = "default";
  bool simulate = false, json = false, quiet = false;
};

std::vector<std::string> split_topics(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream in(list);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (item.empty()) throw_bad_input("--topics '" + list + "': empty topic name");
    out.push_back(item);
  }
  return out;
}

void print_summary(const dds::PlayerReport& r, const std::string& transport) {
  std::printf("bridge: %s -> domain %d (%s): %llu messages, %.1f MB in %.2f s%s\n", r.mcap.c_str(), r.domain,
              transport.c_str(), static_cast<unsigned long long>(r.messages), r.bytes / 1e6, r.wall_s,
              r.stopped ? " (stopped)" : "");
  std::printf("  published %.1f msg/s, %.2f MB/s; the recording's real-time rate is %.1f msg/s, %.2f MB/s "
              "(%.2fx real time, %.1f s of recording, %d pass(es))\n",
              r.messages_per_s(), r.bytes_per_s() / 1e6, r.recording_messages_per_s, r.recording_bytes_per_s / 1e6,
              r.realtime_factor(), r.recording_s, r.loops);
  if (r.rate > 0) {
    std::printf("  lateness behind schedule: p50 %.2f ms, p99 %.2f ms, max %.2f ms\n", r.lateness_p50_ms,
                r.lateness_p99_ms, r.lateness_max_ms);
  }
  std::printf("  %-44s %-34s %9s %10s %8s\n", "topic", "type", "messages", "MB", "readers");
  for (const auto& t : r.topics) {
    std::printf("  %-44s %-34s %9llu %10.2f %8d%s\n", t.topic.c_str(), t.type.c_str(),
                static_cast<unsigned long long>(t.messages), t.bytes / 1e6, t.matched_readers,
                t.malformed ? (" (" + std::to_string(t.malformed) + " malformed skipped)").c_str() : "");
  }
}

void print_sim_summary(const loop::SimBridgeReport& r) {
  std::printf("bridge --simulate: %s seed %llu on domain %d, %.1f s simulated in %.1f s%s\n", r.scenario.c_str(),
              static_cast<unsigned long long>(r.seed), r.domain, r.sim_s, r.wall_s, r.stopped ? " (stopped)" : "");
  std::printf("  cycles %d, dumps %d (%.2f m3 on target), collisions %d, commands received %lld, ticks %lld "
              "(followed %lld, held still %lld)\n",
              r.cycles, r.dumps, r.dumped_m3, r.collisions, static_cast<long long>(r.commands_received),
              static_cast<long long>(r.ticks), static_cast<long long>(r.ticks_followed),
              static_cast<long long>(r.ticks_held));
  std::printf("  published %lld messages, %.1f MB; lateness p50 %.2f ms, p99 %.2f ms\n",
              static_cast<long long>(r.messages), r.bytes / 1e6, r.lateness_p50_ms, r.lateness_p99_ms);
}

void simulate(Args& a) {
  a.sim.participant.domain = a.player.participant.domain;
  a.sim.participant.transport = dds::parse_transport(a.transport);
  a.sim.participant.name = "sensvla_bridge_sim";
  if (a.player.duration_s > 0) a.sim.duration_s = a.player.duration_s;
  dds::StopOnSignal stop;
  a.sim.stop = &stop.flag();
  const loop::SimBridgeReport report = loop::run_sim_bridge(a.sim);
  if (a.json) std::printf("%s\n", loop::to_json(report).c_str());
  else print_sim_summary(report);
}

void bridge(Args& a) {
  if (a.simulate) return simulate(a);
  if (a.player.mcap.empty()) throw_bad_input("bridge: give --mcap FILE");
  a.player.participant.transport = dds::parse_transport(a.transport);
  a.player.participant.name = "sensvla_bridge";
  if (!a.topics.empty()) a.player.topics = split_topics(a.topics);
  dds::StopOnSignal stop;
  a.player.stop = &stop.flag();
  ProgressOptions po;
  po.unit = "msg";
  po.quiet = a.quiet || a.json;
  // Created on the first report (after a second), so that an error before
  // it is the only line on stderr.
  std::optional<Progress> bar;
  a.player.on_progress = [&](const dds::PlayerReport& r) {
    char text[160];
    std::snprintf(text, sizeof(text), "%.2f MB/s, %.1f s of recording, %.2fx real time", r.bytes_per_s() / 1e6,
                  r.recording_s, r.realtime_factor());
    if (!bar) bar.emplace("bridge", 0, po);
    bar->set_postfix(text);
    bar->set(static_cast<int64_t>(r.messages));
  };
  const dds::PlayerReport report = dds::play_recording(a.player);
  if (bar) bar->finish();
  if (a.json) {
    nlohmann::json doc = dds::to_json(report);
    doc["transport"] = a.transport;
    std::printf("%s\n", doc.dump(2).c_str());
  } else {
    print_summary(report, a.transport);
  }
}

void setup(CLI::App& root) {
  auto* cmd = root.add_subcommand("bridge", "Publish a recording on the ROS 2 wire (DDS) with its original timing");
  auto args = std::make_shared<Args>();
  auto* mcap = cmd->add_option("--mcap", args->player.mcap, "the MCAP recording to publish");
  auto* sim = cmd->add_flag("--simulate", args->simulate,
                            "publish a running simulation moved by the /vehicle/command it receives");
  mcap->excludes(sim);
  cmd->add_option("--scenario", args->sim.scenario, "--simulate: loading or driving")->capture_default_str();
  cmd->add_option("--seed", args->sim.seed, "--simulate: the simulation's seed")->capture_default_str();
  cmd->add_option("--faults", args->sim.faults, "--simulate: fault spec TARGET:KIND@START[-END],... (SPEC §10)");
  cmd->add_option("--preset", args->sim.preset, "--simulate: sensor preset demo or paper")->capture_default_str();
  cmd->add_option("--wait-for-node", args->sim.wait_for_node_s,
                  "--simulate: wait up to S seconds for a /vehicle/command publisher before starting");
  cmd->add_option("--rate", args->player.rate, "playback speed; 2 = twice real time, 0 = as fast as possible")
      ->capture_default_str();
  cmd->add_flag("--loop", args->player.loop, "start over at the end of the file");
  cmd->add_option("--duration", args->player.duration_s,
                  "stop after S seconds of wall time (0: no limit; --simulate: the simulated duration, default 60)");
  cmd->add_option("--topics", args->topics,
                  "comma-separated topics to publish (default: every CDR topic but the node's outputs "
                  "/vehicle/command, /runtime/status, /policy/path)");
  cmd->add_flag("--restamp", args->player.restamp, "move header stamps onto the wall clock (for a live node)");
  cmd->add_option("--domain", args->player.participant.domain, "DDS domain id (default: $ROS_DOMAIN_ID or 0)");
  cmd->add_option("--transport", args->transport, "default (shared memory + UDPv4), loopback or loopback-shm")
      ->capture_default_str();
  cmd->add_option("--wait-for-subscribers", args->player.wait_for_subscribers,
                  "before publishing, wait for this many subscribers on every topic");
  cmd->add_option("--wait-timeout", args->player.wait_timeout_s, "seconds to wait for them (default 10)");
  cmd->add_flag("--json", args->json, "print one JSON document on stdout");
  cmd->add_flag("--quiet", args->quiet, "no progress line");
  cmd->callback([args] { bridge(*args); });
}

}  // namespace

SENSVLA_COMMAND("bridge", setup);

}  // namespace sensvla::cli

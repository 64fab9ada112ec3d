// `sensvla record --topics T1,T2,... --out FILE.mcap --duration S [--domain N]
// [--transport T] [--json]`: subscribes to ROS 2 topics over DDS (SPEC §11)
// and writes what arrives to an MCAP recording with our writer, schemas
// embedded as in our recordings (dds/recorder.h), atomically; bounded by
// --duration, and ended early and cleanly by SIGINT/SIGTERM. A topic outside
// the topic table needs its type: --topics /my/topic=std_msgs/msg/String.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "command.h"
#include "core/progress.h"
#include "dds/recorder.h"
#include "dds/stop_signal.h"

namespace sensvla::cli {
namespace {

struct Args {
  dds::RecorderOptions recorder;
  std::string topics, transport = "default";
  bool json = false, quiet = false;
};

void print_summary(const dds::RecorderReport& r, const std::string& transport) {
  std::printf("record: domain %d (%s) -> %s: %llu messages, %.1f MB in %.2f s%s\n", r.domain, transport.c_str(),
              r.out.c_str(), static_cast<unsigned long long>(r.messages), r.bytes / 1e6, r.wall_s,
              r.stopped ? " (stopped by signal)" : "");
  std::printf("  %-44s %-34s %9s %10s %8s %9s %6s\n", "topic", "type", "messages", "MB", "writers", "malformed",
              "lost");
  for (const auto& t : r.topics) {
    std::printf("  %-44s %-34s %9llu %10.2f %8d %9llu %6llu\n", t.topic.c_str(), t.type.c_str(),
                static_cast<unsigned long long>(t.messages), t.bytes / 1e6, t.matched_writers,
                static_cast<unsigned long long>(t.malformed + t.oversize),
                static_cast<unsigned long long>(t.lost + t.dropped_backlog));
    if (!t.last_error.empty()) std::printf("    last error: %s\n", t.last_error.c_str());
  }
}

void record(Args& a) {
  a.recorder.topics = dds::parse_topic_list(a.topics);
  a.recorder.participant.transport = dds::parse_transport(a.transport);
  a.recorder.participant.name = "sensvla_record";
  dds::StopOnSignal stop;
  a.recorder.stop = &stop.flag();
  ProgressOptions po;
  po.unit = "msg";
  po.quiet = a.quiet || a.json;
  // Created on the first report (after a second), so that an error before
  // it is the only line on stderr.
  std::optional<Progress> bar;
  a.recorder.on_progress = [&](const dds::RecorderReport& r) {
    char text[96];
    std::snprintf(text, sizeof(text), "%.1f MB, %.0f of %.0f s", r.bytes / 1e6, r.wall_s, a.recorder.duration_s);
    if (!bar) bar.emplace("record", 0, po);
    bar->set_postfix(text);
    bar->set(static_cast<int64_t>(r.messages));
  };
  // One line when recording begins (scripts wait for it before signalling).
  a.recorder.on_start = [&](int domain) {
    if (a.quiet) return;
    std::fprintf(stderr, "record: %zu topic(s) on domain %d (%s) -> %s for %g s\n", a.recorder.topics.size(), domain,
                 a.transport.c_str(), a.recorder.out.c_str(), a.recorder.duration_s);
  };
  const dds::RecorderReport report = dds::record_topics(a.recorder);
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
  auto* cmd = root.add_subcommand("record", "Record ROS 2 topics from the wire (DDS) into an MCAP file");
  auto args = std::make_shared<Args>();
  cmd->add_option("--topics", args->topics,
                  "comma-separated topics (TOPIC or TOPIC=pkg/msg/Type for topics outside SPEC 2; 'all': every known topic)")
      ->required();
  cmd->add_option("--out", args->recorder.out, "the MCAP file to write (atomically)")->required();
  cmd->add_option("--duration", args->recorder.duration_s, "seconds to record")->required();
  cmd->add_option("--domain", args->recorder.participant.domain, "DDS domain id (default: $ROS_DOMAIN_ID or 0)");
  cmd->add_option("--transport", args->transport, "default (shared memory + UDPv4), loopback or loopback-shm")
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "print one JSON document on stdout");
  cmd->add_flag("--quiet", args->quiet, "no progress line");
  cmd->callback([args] { record(*args); });
}

}  // namespace

SENSVLA_COMMAND("record", setup);

}  // namespace sensvla::cli

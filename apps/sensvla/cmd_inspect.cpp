// `sensvla inspect FILE.mcap [--json]`: what a recording holds (SPEC §2):
// profile, time range, per topic its schema, message count, mean rate and
// largest gap, the metadata records, and every problem found. Damage the
// reader can recover from is listed, not fatal; a file that is not MCAP at
// all is a one-line error with exit status 2.
//
// With --frame T --png OUT.png it instead renders what the machine saw at
// T seconds into the recording (both cameras and the fused lidar BEV, see
// sim/frame_render.h) into a PNG.
#include <cstdio>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "io/image_codec.h"
#include "io/inspect.h"
#include "sim/frame_render.h"

namespace sensvla::cli {
namespace {

struct Args {
  std::string path;
  bool json = false;
  io::InspectOptions options;
  double frame = -1;
  std::string png;
};

void render(const Args& a) {
  sim::FrameRender f = sim::render_frame(a.path, a.frame);
  io::write_png(a.png, f.rgb.data(), f.width, f.height);
  if (a.json) {
    nlohmann::json doc = {{"file", a.path}, {"frame_s", a.frame}, {"stamp_ns", f.stamp_ns}, {"png", a.png},
                          {"width", f.width}, {"height", f.height}, {"front_camera_stamp_ns", f.front_stamp_ns},
                          {"rear_camera_stamp_ns", f.rear_stamp_ns}, {"lidar_sweeps", f.sweeps},
                          {"lidar_points", f.points}, {"notes", f.notes}};
    std::printf("%s\n", doc.dump(2).c_str());
    return;
  }
  std::printf("%s: frame at %.3f s -> %s (%dx%d), %d lidar sweeps, %llu points\n", a.path.c_str(), a.frame,
              a.png.c_str(), f.width, f.height, f.sweeps, static_cast<unsigned long long>(f.points));
  for (const auto& n : f.notes) std::printf("  note: %s\n", n.c_str());
}

void print_human(const io::InspectReport& r) {
  const double seconds = r.message_count ? static_cast<double>(r.end_ns - r.start_ns) * 1e-9 : 0;
  std::printf("%s: profile '%s', %llu messages over %.3f s [%llu, %llu] ns, %llu chunks%s\n", r.path.c_str(),
              r.profile.c_str(), static_cast<unsigned long long>(r.message_count), seconds,
              static_cast<unsigned long long>(r.start_ns), static_cast<unsigned long long>(r.end_ns),
              static_cast<unsigned long long>(r.chunk_count), r.indexed ? " (indexed)" : " (scanned)");
  std::printf("  %-44s %-36s %9s %9s %11s\n", "topic", "schema", "messages", "rate Hz", "max gap ms");
  for (const auto& t : r.topics) {
    std::printf("  %-44s %-36s %9llu %9.2f %11.1f\n", t.topic.c_str(), t.schema.c_str(),
                static_cast<unsigned long long>(t.message_count), t.rate_hz, static_cast<double>(t.max_gap_ns) * 1e-6);
  }
  for (const auto& m : r.metadata) {
    std::printf("  metadata '%s':", m.name.c_str());
    for (const auto& [k, v] : m.metadata) std::printf(" %s=%s", k.c_str(), v.c_str());
    std::printf("\n");
  }
  for (const auto& a : r.attachments) {
    std::printf("  attachment '%s' (%s, %llu bytes)\n", a.name.c_str(), a.media_type.c_str(),
                static_cast<unsigned long long>(a.data_size));
  }
  std::printf("  %zu problem(s)\n", r.problems.size());
  for (const auto& p : r.problems) std::printf("  problem: %s\n", p.message.c_str());
}

void setup(CLI::App& root) {
  auto* cmd = root.add_subcommand("inspect", "Summarise an MCAP recording: topics, rates, gaps, metadata, problems");
  auto args = std::make_shared<Args>();
  cmd->add_option("FILE", args->path, "an .mcap recording")->required();
  cmd->add_flag("--json", args->json, "print one JSON document on stdout");
  cmd->add_flag("--decode", args->options.decode, "decode every message of a known type and report failures");
  cmd->add_flag("--scan", args->options.scan, "ignore the summary and scan the records");
  auto* frame = cmd->add_option("--frame", args->frame, "render the view at T seconds into the recording (needs --png)");
  auto* png = cmd->add_option("--png", args->png, "output PNG of --frame: both cameras and the fused lidar BEV");
  frame->needs(png);
  png->needs(frame);
  cmd->callback([args] {
    if (!args->png.empty()) return render(*args);
    io::InspectReport report = io::inspect_mcap(args->path, args->options);
    if (args->json) {
      std::printf("%s\n", io::to_json(report).dump(2).c_str());
    } else {
      print_human(report);
    }
  });
}

}  // namespace

SENSVLA_COMMAND("inspect", setup);

}  // namespace sensvla::cli

// closed_loop.json, report.md and the episode pictures (see report.h).
#include "closed_loop/report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/format.h"
#include "viz/canvas.h"
#include "viz/plot.h"

namespace sensvla::loop {
namespace {

std::string picture_name(int episode, const char* what) { return episode_stem(episode) + "_" + what + ".png"; }

std::string fmt(double v, const char* f = "%.2f") { return v < 0 ? "–" : format_number(f, v); }

viz::Series events_series(const EpisodeResult& e, const std::string& kind, viz::Color color) {
  viz::Series s;
  s.name = kind;
  s.color = color;
  s.markers = true;
  s.thickness = 0;
  for (const auto& m : e.events) {
    if (m.kind != kind) continue;
    // The machine's position at the event: the tick nearest to it.
    auto it = std::lower_bound(e.ticks.begin(), e.ticks.end(), m.t, [](const TickTrace& k, double t) { return k.t < t; });
    if (it == e.ticks.end()) continue;
    s.x.push_back(it->x), s.y.push_back(it->y);
  }
  return s;
}

void top_down_picture(const EpisodeResult& e, int episode, const std::string& path) {
  viz::Chart c;
  c.title = "episode " + std::to_string(episode) + " (seed " + std::to_string(e.seed) + "): route, policy vs expert";
  c.x.label = "x (m)";
  c.y.label = "y (m)";
  viz::Series expert{"expert", {}, {}, viz::colors::kGrey, 2, false};
  for (const auto& p : e.expert_path) expert.x.push_back(p.x), expert.y.push_back(p.y);
  viz::Series policy{"runtime", {}, {}, viz::colors::kBlue, 2, false};
  for (const auto& k : e.ticks) policy.x.push_back(k.x), policy.y.push_back(k.y);
  // Equal scales: one square range around both routes.
  double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  for (const auto* s : {&expert, &policy})
    for (size_t i = 0; i < s->x.size(); ++i)
      x0 = std::min(x0, s->x[i]), x1 = std::max(x1, s->x[i]), y0 = std::min(y0, s->y[i]), y1 = std::max(y1, s->y[i]);
  if (x0 <= x1) {
    const double half = std::max({x1 - x0, y1 - y0, 10.0}) / 2 + 2;
    const double cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    c.x.min = cx - half, c.x.max = cx + half, c.y.min = cy - half, c.y.max = cy + half;
  }
  c.series = {expert, policy, events_series(e, "fill", viz::colors::kOrange), events_series(e, "dump", viz::colors::kGreen),
              events_series(e, "collision", viz::colors::kRed)};
  viz::save_chart_png(c, path, 720, 720);
}

void commands_picture(const EpisodeResult& e, int episode, const std::string& path) {
  viz::Canvas canvas(1000, 760);
  auto series = [&](const char* name, viz::Color color, auto get) {
    viz::Series s{name, {}, {}, color, 2, false};
    for (const auto& k : e.ticks) s.x.push_back(k.t), s.y.push_back(get(k));
    return s;
  };
  auto chart = [](const std::string& title, const char* y) {
    viz::Chart c;
    c.title = title;
    c.x.label = "t (s)";
    c.y.label = y;
    return c;
  };
  viz::Chart speed = chart("episode " + std::to_string(episode) + ": speed and steering", "m/s, rad");
  speed.series = {series("vx command", viz::colors::kBlue, [](const TickTrace& k) { return k.cmd_vx; }),
                  series("vx measured", viz::colors::kGrey, [](const TickTrace& k) { return k.vx; }),
                  series("articulation command", viz::colors::kOrange, [](const TickTrace& k) { return k.cmd_articulation; })};
  viz::Chart tools = chart("boom and bucket rates", "rad/s");
  tools.series = {series("boom rate", viz::colors::kGreen, [](const TickTrace& k) { return k.cmd_boom; }),
                  series("bucket rate", viz::colors::kRed, [](const TickTrace& k) { return k.cmd_bucket; })};
  viz::Chart modes = chart("mode: 0 nominal, 1 degraded, 2 stopping/stopped (dots: transitions)", "level");
  modes.y.min = -0.2, modes.y.max = 2.2;
  modes.series = {series("mode level", viz::colors::kBlack, [](const TickTrace& k) { return runtime::mode_level(k.mode); })};
  viz::Series marks{"transition", {}, {}, viz::colors::kRed, 0, true};
  for (const auto& [t, m] : e.transitions) marks.x.push_back(t), marks.y.push_back(runtime::mode_level(m));
  modes.series.push_back(marks);
  viz::draw_chart(canvas, speed, 0, 0, 1000, 300);
  viz::draw_chart(canvas, tools, 0, 300, 1000, 240);
  viz::draw_chart(canvas, modes, 0, 540, 1000, 220);
  canvas.save_png(path);
}

}  // namespace

std::string drive_report_markdown(const DriveResult& r) {
  std::ostringstream md;
  const DriveOptions& o = r.options;
  const bool loading = o.scenario == "loading";
  md << "# Closed loop: " << r.policy_name << ", " << o.scenario << "\n\n";
  md << "Policy `" << o.policy << "`, executor `" << runtime::executor_kind_name(o.executor) << "`, latency `"
     << o.latency.name() << "`, faults `" << (o.faults.empty() ? "none" : o.faults) << "`, " << r.episodes.size()
     << " episode(s) of " << format_number("%g", o.duration_s) << " s from seed " << o.seed << ".\n\n";
  const nlohmann::json s = summary_json(r.episodes);
  md << "## Summary\n\n| success | " << (loading ? "cycles | m³ dumped" : "tunnel progress (m)")
     << " | collisions | path deviation (m) | max chunk jump (m) | jerk RMS (m/s³) | safety stops | deadline misses | nominal share |\n";
  md << "| --- | --- |" << (loading ? " --- |" : "") << " --- | --- | --- | --- | --- | --- | --- |\n";
  md << "| " << fmt(s["success_rate"].get<double>() * 100, "%.0f %%") << " | ";
  if (loading) md << fmt(s["cycles_mean"].get<double>()) << " | " << fmt(s["dumped_m3_mean"].get<double>()) << " | ";
  else md << fmt(s["tunnel_progress_m_mean"].get<double>(), "%.1f") << " | ";
  md << fmt(s["collisions_mean"].get<double>()) << " | " << fmt(s["path_deviation_m_mean"].get<double>()) << " | "
     << fmt(s["max_chunk_jump_mean"].get<double>(), "%.3f") << " | " << fmt(s["jerk_rms_mean"].get<double>()) << " | "
     << fmt(s["safety_stops_mean"].get<double>()) << " | " << fmt(s["deadline_misses_mean"].get<double>()) << " | "
     << fmt(s["nominal_share"].get<double>() * 100, "%.0f %%") << " |\n\n";
  md << "## Episodes\n\n| # | seed | success | " << (loading ? "cycles (expert) | m³ | cycle s (expert)" : "progress m (expert) | exit")
     << " | collisions | min clearance (m) | deviation (m) | jump (m) | min cos | jerk | nominal / degraded / stop s | stops | misses | latency p50/p99 ms | compute p50/p99 ms |\n";
  md << "| --- | --- | --- | --- | --- |" << (loading ? " --- |" : "") << " --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (size_t i = 0; i < r.episodes.size(); ++i) {
    const EpisodeResult& e = r.episodes[i];
    md << "| " << i << " | " << e.seed << " | " << (e.success ? "yes" : "no") << " | ";
    if (loading)
      md << e.cycles << " (" << e.expert_cycles << ") | " << fmt(e.dumped_m3) << " | " << fmt(e.mean_cycle_s, "%.1f") << " ("
         << fmt(e.expert_mean_cycle_s, "%.1f") << ") | ";
    else
      md << fmt(e.tunnel_progress_m, "%.1f") << " (" << fmt(e.expert_tunnel_progress_m, "%.1f") << ") | "
         << (e.tunnel_exit ? "yes" : "no") << " | ";
    md << e.collisions << " | " << fmt(e.min_clearance_m) << " | " << fmt(e.path_deviation_m) << " | "
       << fmt(e.max_chunk_jump, "%.3f") << " | " << fmt(e.min_boundary_cosine, "%.3f") << " | " << fmt(e.jerk_rms) << " | "
       << fmt(e.mode_s[0], "%.1f") << " / " << fmt(e.mode_s[1] + e.mode_s[2], "%.1f") << " / "
       << fmt(e.mode_s[3] + e.mode_s[4], "%.1f") << " | " << e.safety_stops << " | " << e.deadline_misses << " | "
       << fmt(e.inference_p50_ms, "%.0f") << " / " << fmt(e.inference_p99_ms, "%.0f") << " | " << fmt(e.compute_p50_ms, "%.1f")
       << " / " << fmt(e.compute_p99_ms, "%.1f") << " |\n";
  }
  md << "\nLatency is the time from an observation to its chunk's arrival in simulated time; compute is the wall "
        "time the chunk took on this machine. Degraded = no_camera + no_lidar; stop = stopping + stopped "
        "(including the start-up hold until every stream has spoken).\n\n";
  for (size_t i = 0; i < r.episodes.size(); ++i) {
    md << "### Episode " << i << "\n\n![route](" << picture_name(static_cast<int>(i), "top") << ") ![commands]("
       << picture_name(static_cast<int>(i), "commands") << ")\n\n";
    if (!r.episodes[i].mcap.empty())
      md << "Recording: `" << std::filesystem::path(r.episodes[i].mcap).filename().string() << "` (open in Foxglove).\n\n";
  }
  return md.str();
}

void write_drive_outputs(const DriveResult& r, const std::string& out_dir) {
  std::filesystem::create_directories(out_dir);
  const std::filesystem::path dir(out_dir);
  for (size_t i = 0; i < r.episodes.size(); ++i) {
    top_down_picture(r.episodes[i], static_cast<int>(i), (dir / picture_name(static_cast<int>(i), "top")).string());
    commands_picture(r.episodes[i], static_cast<int>(i), (dir / picture_name(static_cast<int>(i), "commands")).string());
  }
  write_file_atomic((dir / "closed_loop.json").string(), closed_loop_json(r).dump(2) + "\n");
  write_file_atomic((dir / "report.md").string(), drive_report_markdown(r));
}

}  // namespace sensvla::loop

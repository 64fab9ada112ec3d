// `sensvla drive`: episodes, closed_loop.json (see drive.h).
#include "closed_loop/drive.h"

#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "closed_loop/chunk_source.h"
#include "core/error.h"
#include "core/format.h"
#include "runtime/faults.h"
#include "sim/presets.h"

namespace sensvla::loop {

void validate(const DriveOptions& o) {
  if (o.scenario != "loading" && o.scenario != "driving")
    throw_bad_input("--scenario: expected loading or driving, got '" + o.scenario + "'");
  if (!(o.duration_s >= 1 && o.duration_s <= 3600))
    throw_bad_input("--duration: expected 1..3600 seconds, got " + format_number("%g", o.duration_s));
  if (o.episodes < 1 || o.episodes > 10000) throw_bad_input("--episodes: expected 1..10000, got " + std::to_string(o.episodes));
  if (o.receding_steps < 1 || o.receding_steps > 10)
    throw_bad_input("--receding-steps: expected 1..10, got " + std::to_string(o.receding_steps));
  runtime::FaultPlan::parse(o.faults);
  sim::preset_by_name(o.preset);
  if (source_kind(o.policy) == SourceKind::Model && !std::filesystem::is_directory(o.policy))
    throw_bad_input("--policy: expected expert, zero or a checkpoint directory, got '" + o.policy +
                    "' (no such directory)");
}

DriveResult drive(const DriveOptions& o, const std::function<void(double)>& progress) {
  validate(o);
  if (!o.out_dir.empty()) std::filesystem::create_directories(o.out_dir);
  DriveResult result;
  result.options = o;
  std::unique_ptr<ChunkSource> model;
  if (source_kind(o.policy) == SourceKind::Model) model = make_model_source(o.policy, o.device);
  result.policy_name = model ? model->name() : o.policy;
  for (int e = 0; e < o.episodes; ++e) result.episodes.push_back(run_episode(o, e, model.get(), progress));
  return result;
}

namespace {

nlohmann::json nullable(double v) { return v < 0 ? nlohmann::json(nullptr) : nlohmann::json(v); }
// JSON has no infinity: no obstacle in the scene is null.
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json episode_json(const EpisodeResult& e) {
  nlohmann::json modes = nlohmann::json::object();
  for (int m = 0; m < 5; ++m) modes[runtime::mode_name(static_cast<runtime::Mode>(m))] = e.mode_s[m];
  return {{"seed", e.seed},
          {"success", e.success},
          {"duration_s", e.duration_s},
          {"cycles", e.cycles},
          {"dumped_m3", e.dumped_m3},
          {"mean_cycle_s", nullable(e.mean_cycle_s)},
          {"tunnel_progress_m", e.tunnel_progress_m},
          {"tunnel_length_m", e.tunnel_length_m},
          {"collisions", e.collisions},
          {"min_clearance_m", finite_or_null(e.min_clearance_m)},
          {"path_deviation_m", e.path_deviation_m},
          {"max_chunk_jump", e.max_chunk_jump},
          {"min_boundary_cosine", e.min_boundary_cosine},
          {"max_chunk_accel", e.max_chunk_accel},
          {"jerk_rms", e.jerk_rms},
          {"mode_s", modes},
          {"safety_stops", e.safety_stops},
          {"deadline_misses", e.deadline_misses},
          {"chunks", e.chunks},
          {"compute_failures", e.compute_failures},
          {"inference_ms", {{"p50", e.inference_p50_ms}, {"p99", e.inference_p99_ms}}},
          {"compute_ms", {{"p50", e.compute_p50_ms}, {"p99", e.compute_p99_ms}}},
          {"expert_cycles", e.expert_cycles},
          {"expert_mean_cycle_s", nullable(e.expert_mean_cycle_s)},
          {"expert_tunnel_progress_m", e.expert_tunnel_progress_m},
          {"faults_injected", {{"dropped", e.faults.dropped}, {"frozen", e.faults.frozen}, {"black", e.faults.blackened},
                               {"sparse", e.faults.sparsified}, {"nan", e.faults.poisoned}, {"delayed", e.faults.delayed}}},
          {"mcap", e.mcap},
          {"wall_s", e.wall_s},
          {"cpu", {{"runtime_s", e.cpu.runtime_s}, {"inference_s", e.cpu.inference_s}, {"simulator_s", e.cpu.simulator_s},
                   {"tick_p50_us", e.cpu.tick_p50_us}, {"tick_p99_us", e.cpu.tick_p99_us}}}};
}

}  // namespace

nlohmann::json summary_json(const std::vector<EpisodeResult>& eps) {
  const double n = std::max<double>(1, static_cast<double>(eps.size()));
  double success = 0, cycles = 0, collisions = 0, dumped = 0, progress = 0, deviation = 0, jump = 0, jerk = 0, stops = 0,
         misses = 0, nominal = 0;
  for (const auto& e : eps) {
    success += e.success, cycles += e.cycles, collisions += e.collisions, dumped += e.dumped_m3;
    progress += e.tunnel_progress_m, deviation += e.path_deviation_m, jump += e.max_chunk_jump, jerk += e.jerk_rms;
    stops += e.safety_stops, misses += static_cast<double>(e.deadline_misses), nominal += e.mode_s[0] / std::max(1.0, e.duration_s);
  }
  return {{"episodes", eps.size()},          {"success_rate", success / n},     {"cycles_mean", cycles / n},
          {"collisions_mean", collisions / n}, {"dumped_m3_mean", dumped / n},     {"tunnel_progress_m_mean", progress / n},
          {"path_deviation_m_mean", deviation / n}, {"max_chunk_jump_mean", jump / n}, {"jerk_rms_mean", jerk / n},
          {"safety_stops_mean", stops / n},   {"deadline_misses_mean", misses / n}, {"nominal_share", nominal / n}};
}

nlohmann::json closed_loop_json(const DriveResult& r) {
  nlohmann::json doc = {{"policy", r.policy_name},
                        {"checkpoint", source_kind(r.options.policy) == SourceKind::Model ? r.options.policy : ""},
                        {"scenario", r.options.scenario},
                        {"executor", runtime::executor_kind_name(r.options.executor)},
                        {"latency", r.options.latency.name()},
                        {"faults", r.options.faults},
                        {"seed", r.options.seed},
                        {"episodes", nlohmann::json::array()}};
  for (const auto& e : r.episodes) doc["episodes"].push_back(episode_json(e));
  doc["summary"] = summary_json(r.episodes);
  return doc;
}

}  // namespace sensvla::loop

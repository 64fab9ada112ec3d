// `sensvla drive` (SPEC §10): N closed-loop episodes of one policy, the
// closed_loop.json document and the report. See episode.h for one episode.
//
// closed_loop.json follows SPEC §10's schema; beside its fields each episode
// carries the expert's figures from the same seed (expert_cycles,
// expert_mean_cycle_s, expert_tunnel_progress_m), the smoothness details
// (min_boundary_cosine, max_chunk_accel), chunk and fault counters, and the
// wall-clock and CPU figures (compute_ms, wall_s, cpu: the only values that differ
// between two runs of the same seed with fixed latency).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "closed_loop/episode.h"

namespace sensvla::loop {

struct DriveResult {
  DriveOptions options;
  std::string policy_name;  // expert | zero | sensvla | baseline
  std::vector<EpisodeResult> episodes;
};

// Checks everything that can be checked before an episode runs (scenario,
// duration, episodes, the fault spec, the policy: a checkpoint directory
// must exist); BadInput with one line otherwise.
void validate(const DriveOptions& options);

// Runs the episodes; `progress` receives simulated seconds.
DriveResult drive(const DriveOptions& options, const std::function<void(double)>& progress = {});

nlohmann::json closed_loop_json(const DriveResult& result);
// The summary block: success rate, means of the episode figures.
nlohmann::json summary_json(const std::vector<EpisodeResult>& episodes);

}  // namespace sensvla::loop

// Operator phases in the evaluation (eval/phase.h): every prompt the
// simulator's expert gives, over loading and driving sessions, maps to the
// group of the phase it is in (so the prompt table copied into eval cannot
// drift from sim/operator.cpp unnoticed); foreign prompts are "unknown";
// and the per-phase metrics partition the executed draw's records: their
// sample counts, squared errors and FDE/ADE sums add up to the aggregate.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include <nlohmann/json.hpp>

#include "eval/metrics.h"
#include "eval/phase.h"
#include "sim/operator.h"
#include "sim/session.h"

namespace sensvla::eval {
namespace {

// Steps a session with the scripted expert; returns the phase groups seen.
std::set<std::string> check_session(const std::string& scenario, uint64_t seed, double seconds) {
  sim::SimOptions o;
  o.scenario = scenario, o.duration_s = seconds, o.seed = seed;
  o.faults = false, o.write_bev = false;
  sim::Session s(o, 0, {});
  std::set<std::string> seen;
  while (!s.done()) {
    s.step();
    const std::string phase = sim::phase_name(s.expert().phase());
    const std::string group = phase_group_of(phase);
    EXPECT_NE(group, kUnknownPhase) << phase;
    EXPECT_EQ(phase_of_prompt(s.expert().prompt()), group) << "prompt '" << s.expert().prompt() << "' in " << phase;
    EXPECT_EQ(phase_task_group(group), scenario);
    seen.insert(group);
  }
  return seen;
}

TEST(Phase, SimulatorPromptsNameTheirPhaseGroup) {
  // 30 s of loading reach the first dump (tests/sim: it ends at 26.5 s) and the back-off after it.
  const auto loading = check_session("loading", 42, 30.0);
  EXPECT_TRUE(loading.count("load") && loading.count("carry")) << loading.size();
  const auto driving = check_session("driving", 7, 12.0);
  EXPECT_TRUE(driving.count("drive"));
}

TEST(Phase, EveryParaphraseAndDumpName) {
  EXPECT_EQ(phase_of_prompt("Load material from the pile and dump it into the hopper"), "load");
  EXPECT_EQ(phase_of_prompt("Drive to the truck and empty the bucket"), "carry");
  EXPECT_EQ(phase_of_prompt("Back away and head to the pile again"), "return");
  EXPECT_EQ(phase_of_prompt("Reverse a short distance"), "reverse");
  EXPECT_EQ(phase_of_prompt("Park at the exit"), "arrived");
  EXPECT_EQ(phase_of_prompt("Drive to the X and empty the bucket"), "carry");   // a one-character dump name
  EXPECT_EQ(phase_of_prompt("Drive to the  and empty the bucket"), kUnknownPhase);  // no dump name
  EXPECT_EQ(phase_of_prompt(""), kUnknownPhase);
  EXPECT_EQ(phase_of_prompt("load the truck"), kUnknownPhase);
  EXPECT_EQ(phase_group_of("penetrate"), "load");
  EXPECT_EQ(phase_group_of("flying"), kUnknownPhase);
  EXPECT_EQ(phase_task_group(kUnknownPhase), "");
}

PredictionRecord random_record(std::mt19937& rng, int i, const std::string& ablation, int draw) {
  static const char* phases[] = {"load", "carry", "return", "drive", "stop", ""};
  std::normal_distribution<double> n(0.0, 1.0);
  PredictionRecord r;
  r.sequence = "seq_" + std::to_string(i % 5);
  r.sample = sample_id(r.sequence, i);
  r.phase = phases[i % 6];
  r.task_group = i % 6 >= 3 ? "driving" : "loading";
  r.ablation = ablation;
  r.draw = draw;
  for (int k = 0; k < kChunk; ++k)
    for (int d = 0; d < kActionDim; ++d) r.predicted[k][d] = n(rng), r.ground_truth[k][d] = n(rng) * 0.5;
  return r;
}

TEST(Phase, PhaseSplitSumsToTheAggregate) {
  std::mt19937 rng(1);
  std::vector<PredictionRecord> records;
  for (const char* ablation : {"full", "no-bev"})
    for (int i = 0; i < 60; ++i)
      for (int draw = 0; draw < 2; ++draw) records.push_back(random_record(rng, i, ablation, draw));
  ComponentStats stats;
  stats.names.assign(kComponentKeys.begin(), kComponentKeys.end());
  stats.mean.assign(kActionDim, 0.0);
  stats.std = {0.5, 0.2, 0.1, 0.1, 0.3, 0.3};
  const EvalMetrics m = compute_metrics(records, stats);
  const nlohmann::json j = metrics_to_json(m);
  ASSERT_EQ(m.phases.size(), 2u);
  for (const auto& [ablation, phases] : m.phases) {
    EXPECT_EQ(phases.size(), 6u) << ablation;  // five groups and "unknown" (the empty phase)
    EXPECT_TRUE(phases.count(kUnknownPhase));
    const GroupMetrics& all = m.ablations.at(ablation).groups.at("aggregate");
    int64_t samples = 0;
    double fde = 0, ade = 0;
    std::array<double, kActionDim> se{};
    for (const auto& [phase, g] : phases) {
      samples += g.samples;
      fde += g.fde * double(g.samples), ade += g.ade * double(g.samples);
      ASSERT_EQ(g.se.size(), size_t{kActionDim});
      for (int d = 0; d < kActionDim; ++d) {
        se[d] += g.se[d];
        EXPECT_NEAR(g.rmse.at(kComponentKeys[d]), std::sqrt(g.se[d] / (double(g.samples) * kChunk)), 1e-12);
      }
      EXPECT_TRUE(j["diagnostics"]["phases"][ablation].contains(phase));
    }
    EXPECT_EQ(samples, all.samples);  // draw 0 only: 60
    EXPECT_EQ(samples, 60);
    EXPECT_NEAR(fde, all.fde * double(all.samples), 1e-9);
    EXPECT_NEAR(ade, all.ade * double(all.samples), 1e-9);
    for (int d = 0; d < kActionDim; ++d) {
      const double rmse = all.rmse.at(kComponentKeys[d]);
      EXPECT_NEAR(se[d], rmse * rmse * double(all.samples) * kChunk, 1e-9 * se[d]) << kComponentKeys[d];
    }
  }
  // The phase survives predictions.jsonl.
  const auto back = record_from_json(record_to_json(records[1]), "test");
  EXPECT_EQ(back.phase, records[1].phase);
}

}  // namespace
}  // namespace sensvla::eval

// `sensvla demo` end to end at its smoke scale: every stage runs through the
// real libraries and the report carries both tables, the three findings
// (each stated as holding or not), the pictures and the stage timings; the
// evaluations it keeps recompute to the numbers it reports; a directory
// that is not a demo's is never overwritten.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/norm_stats.h"
#include "eval/metrics.h"
#include "test_util.h"

namespace sensvla::pipeline {
namespace {

namespace fs = std::filesystem;
using sensvla::testing::read_bytes;
using sensvla::testing::run;
using sensvla::testing::sensvla_binary;

TEST(DemoCli, SmokeScaleProducesTheReport) {
  sensvla::testing::TempDir tmp;
  const std::string out = tmp.path() + "/demo";
  auto r = run(sensvla_binary() + " demo --scale smoke --quiet --json --jobs 2 --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["scale"], "smoke");
  ASSERT_EQ(doc["stages"].size(), 11u);
  ASSERT_EQ(doc["findings"].size(), 3u);

  const std::string report = read_bytes(out + "/report.md");
  for (const char* needle : {"## Table I", "## Table II", "| no-bev |", "| loading | Δ vs baseline |",
                             "Discard report", "## Time per stage", "v_x RMSE on the loading group",
                             "test sequences (1 of each group: every figure of this report)", "LoRA trained in steps",
                             "## Closed loop", "## Vision-tower pretraining", "| sensvla | loading | none |", "| baseline | driving | cameras:black@4 |"})
    EXPECT_NE(report.find(needle), std::string::npos) << needle;
  for (const auto& f : doc["findings"]) {
    const std::string verdict = "**" + f["verdict"].get<std::string>() + "**";
    EXPECT_NE(report.find(f["claim"].get<std::string>() + ": " + verdict), std::string::npos) << f.dump();
  }
  ASSERT_GE(doc["pictures"].size(), 3u);
  for (const auto& p : doc["pictures"]) {
    const std::string png = read_bytes(out + "/" + p["file"].get<std::string>());
    ASSERT_GT(png.size(), 8u) << p.dump();
    EXPECT_EQ(png.substr(1, 3), "PNG");
    EXPECT_NE(report.find("](" + p["file"].get<std::string>() + ")"), std::string::npos);
  }
  EXPECT_TRUE(fs::exists(out + "/bev/encoder.safetensors"));
  // Both models train on the pretrained vision tower.
  EXPECT_TRUE(fs::exists(out + "/vlm_vision/model.safetensors"));
  EXPECT_EQ(doc["vision"]["steps"], 6);
  // The closed-loop stage: each model, scenario and fault, a report and its pictures, no episode MCAPs.
  ASSERT_EQ(doc["closed_loop"]["runs"].size(), 8u);
  for (const auto& r : doc["closed_loop"]["runs"]) {
    const std::string dir = out + "/" + fs::path(r["report"].get<std::string>()).parent_path().string();
    EXPECT_TRUE(fs::exists(dir + "/closed_loop.json")) << dir;
    EXPECT_TRUE(fs::exists(dir + "/episode_000_top.png")) << dir;
    EXPECT_FALSE(fs::exists(dir + "/episode_000.mcap")) << dir;
  }
  EXPECT_TRUE(fs::exists(out + "/train/sensvla/loss.png"));
  // The smoke scale trains each model with two seeds: the second seed's runs, their evaluations, the
  // summary across seeds and the findings on the seeds' mean.
  EXPECT_EQ(doc["seeds"]["seeds"], nlohmann::json({0, 1}));
  for (const char* model : {"baseline", "sensvla"}) {
    EXPECT_TRUE(fs::exists(out + "/seeds/1/train/" + model + "/last/state.json")) << model;
    EXPECT_TRUE(fs::exists(out + "/seeds/1/eval/" + model + "/metrics.json")) << model;
  }
  EXPECT_TRUE(fs::is_directory(out + "/cache/vision"));  // one cache of frozen encoder outputs for every run
  EXPECT_FALSE(fs::exists(out + "/train/baseline/cache"));
  ASSERT_EQ(doc["seeds"]["summary"]["findings"].size(), 3u);
  for (const auto& f : doc["seeds"]["summary"]["findings"]) EXPECT_EQ(f["difference"]["values"].size(), 2u);
  EXPECT_NE(doc["findings"][0]["numbers"].get<std::string>().find("mean of 2 training seeds"), std::string::npos);
  for (const char* needle : {"## Across training seeds", "| Δ× no-cam |", "Decided on the first seed's models alone",
                             "| sensvla | 1 |"})
    EXPECT_NE(report.find(needle), std::string::npos) << needle;
  // Scored on the test split: the held-out tail of each group, none of it trained or validated on.
  EXPECT_EQ(doc["data"]["sequences_by_split"]["test"], 2);
  EXPECT_EQ(doc["eval"]["sensvla"]["scored_split"], "test");
  EXPECT_EQ(doc["eval"]["sensvla"]["scored_sequences"].size(), 2u);

  // The kept predictions recompute to the reported Agg of every ablation.
  for (const char* model : {"baseline", "sensvla"}) {
    std::ifstream in(out + "/eval/" + model + "/metrics.json");
    const auto metrics = nlohmann::json::parse(in);
    std::ifstream st(out + "/train/" + model + "/best/state.json");
    const auto state = nlohmann::json::parse(st);
    const NormStats stats = norm_stats_from_json(state["norm_stats"], "state.json");
    const auto again = eval::metrics_to_json(eval::compute_metrics(eval::read_predictions(out + "/eval/" + model + "/predictions.jsonl"), stats.action));
    for (const auto& [name, a] : metrics["ablations"].items())
      EXPECT_DOUBLE_EQ(a["agg_z"].get<double>(), again["ablations"][name]["agg_z"].get<double>()) << model << " " << name;
    EXPECT_EQ(metrics["model"], model);
  }

  // A rerun replaces a demo directory, but refuses one that is not.
  const std::string other = tmp.path() + "/not-a-demo";
  fs::create_directories(other);
  sensvla::testing::write_bytes(other + "/precious.txt", "keep me");
  auto bad = run(sensvla_binary() + " demo --scale smoke --quiet --out " + other);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("not a previous demo directory"), std::string::npos) << bad.err;
  EXPECT_EQ(read_bytes(other + "/precious.txt"), "keep me");
}

}  // namespace
}  // namespace sensvla::pipeline

// Evaluation metrics against values computed by hand on tiny synthetic
// predictions (RMSE, dx+dy, FDE/ADE, stratification, Agg, Δ×, best-of-K),
// the predictions.jsonl round trip and the report tables.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "eval/metrics.h"
#include "eval/report.h"
#include "test_util.h"

namespace sensvla::eval {
namespace {

using sensvla::testing::error_of;

ComponentStats action_stats() {
  ComponentStats s;
  for (int i = 0; i < kActionDim; ++i) s.names.push_back(kActionNames[i]);
  s.mean = {0, 0, 0, 0, 0, 0};
  s.std = {2, 1, 1, 1, 1, 1};
  s.min = s.q01 = {-9, -9, -9, -9, -9, -9};
  s.max = s.q99 = {9, 9, 9, 9, 9, 9};
  s.count = 100;
  return s;
}

// Ground truth with some structure; the prediction adds `error(k, d)`.
template <class F>
PredictionRecord record(const std::string& sample, const std::string& group, const std::string& ablation, F error,
                        int draw = 0) {
  PredictionRecord r{sample, "seq-" + sample, group, ablation, draw, {}, {}};
  for (int k = 0; k < kChunk; ++k)
    for (int d = 0; d < kActionDim; ++d) {
      r.ground_truth[k][d] = 0.1 * k + d;
      r.predicted[k][d] = r.ground_truth[k][d] + error(k, d);
    }
  return r;
}

std::vector<PredictionRecord> two_samples(const std::string& ablation, double scale) {
  // Loading: vx off by 1 everywhere, dx off by 0.1 everywhere.
  auto loading = record("a", "loading", ablation, [&](int, int d) { return scale * (d == 0 ? 1.0 : d == 2 ? 0.1 : 0.0); });
  // Driving: vx off by 3 everywhere, dy off by 0.2 at the last step only.
  auto driving = record("b", "driving", ablation,
                        [&](int k, int d) { return scale * (d == 0 ? 3.0 : (d == 3 && k == 9) ? 0.2 : 0.0); });
  return {loading, driving};
}

TEST(Metrics, RmseDisplacementAndRolloutByHand) {
  auto m = compute_metrics(two_samples("full", 1.0), action_stats());
  const auto& full = m.ablations.at("full");
  const auto& agg = full.groups.at("aggregate");
  const auto& load = full.groups.at("loading");
  const auto& drive = full.groups.at("driving");
  EXPECT_EQ(agg.samples, 2);
  EXPECT_NEAR(load.rmse.at("vx"), 1.0, 1e-12);
  EXPECT_NEAR(drive.rmse.at("vx"), 3.0, 1e-12);
  EXPECT_NEAR(agg.rmse.at("vx"), std::sqrt(5.0), 1e-12);  // sqrt((10*1 + 10*9) / 20)
  EXPECT_NEAR(agg.rmse.at("steer"), 0.0, 1e-12);
  EXPECT_NEAR(load.rmse.at("dx"), 0.1, 1e-12);
  EXPECT_NEAR(drive.rmse.at("dy"), std::sqrt(0.04 / 10), 1e-12);
  EXPECT_NEAR(agg.rmse.at("dx+dy"), std::sqrt((10 * 0.01 + 0.04) / 20), 1e-12);
  // Loading path error grows 0.1 per step: FDE 1.0, ADE mean(0.1..1.0) = 0.55.
  EXPECT_NEAR(load.fde, 1.0, 1e-12);
  EXPECT_NEAR(load.ade, 0.55, 1e-12);
  // Driving: 0.2 off only after the last step: FDE 0.2, ADE 0.02.
  EXPECT_NEAR(drive.fde, 0.2, 1e-12);
  EXPECT_NEAR(drive.ade, 0.02, 1e-12);
  EXPECT_NEAR(agg.fde, 0.6, 1e-12);
  EXPECT_NEAR(agg.ade, 0.285, 1e-12);
  // Per-step: loading dx error is 0.1 at every step; driving dy only at step 9.
  EXPECT_NEAR(load.rmse_per_step[4].at("dx"), 0.1, 1e-12);
  EXPECT_NEAR(drive.rmse_per_step[8].at("dy"), 0.0, 1e-12);
  EXPECT_NEAR(drive.rmse_per_step[9].at("dy"), 0.2, 1e-12);
  // Agg: z-space RMSE (vx std 2) averaged over six components.
  const double agg_z = (std::sqrt(5.0) / 2 + 0 + std::sqrt(0.1 / 20) + std::sqrt(0.04 / 20)) / 6;
  EXPECT_NEAR(full.agg_z, agg_z, 1e-12);
  EXPECT_NEAR(full.delta_x, 1.0, 1e-12);
  EXPECT_TRUE(m.best_of_k.empty());
}

TEST(Metrics, DeltaTimesIsAggOverFull) {
  auto records = two_samples("full", 1.0);
  for (auto& r : two_samples("no-bev", 2.0)) records.push_back(r);
  for (auto& r : two_samples("no-cam", 0.5)) records.push_back(r);
  auto m = compute_metrics(records, action_stats());
  EXPECT_NEAR(m.ablations.at("no-bev").delta_x, 2.0, 1e-12);
  EXPECT_NEAR(m.ablations.at("no-cam").delta_x, 0.5, 1e-12);
  EXPECT_NEAR(m.ablations.at("no-bev").agg_z, 2 * m.ablations.at("full").agg_z, 1e-12);
}

TEST(Metrics, HeadlineIsDrawZeroBesideTheDrawMeanAndBestOfK) {
  std::vector<PredictionRecord> records;
  records.push_back(record("a", "loading", "full", [](int, int d) { return d == 0 ? 2.0 : 0.0; }, 0));
  records.push_back(record("a", "loading", "full", [](int, int d) { return d == 0 ? -1.0 : 0.0; }, 1));
  auto m = compute_metrics(records, action_stats());
  EXPECT_EQ(m.draws, 2);
  EXPECT_NEAR(m.ablations.at("full").groups.at("aggregate").rmse.at("vx"), 2.0, 1e-12);  // draw 0, executed
  EXPECT_EQ(m.ablations.at("full").groups.at("aggregate").samples, 1);
  EXPECT_NEAR(m.draw_mean.at("full").groups.at("aggregate").rmse.at("vx"), 0.5, 1e-12);  // mean chunk (2 - 1) / 2
  EXPECT_EQ(m.draw_mean.at("full").groups.at("aggregate").samples, 1);
  // Per-sequence sums: one record, vx off by 2 at every step.
  const auto& sums = m.ablations.at("full").sequences.at("seq-a");
  EXPECT_EQ(sums.records, 1);
  EXPECT_NEAR(sums.se[0], 4.0 * kChunk, 1e-12);
  const auto back = sequence_sums_from_json(metrics_to_json(m)["ablations"]["full"]["per_sequence"], "metrics.json");
  EXPECT_NEAR(back.at("seq-a").se[0], sums.se[0], 1e-12);
  EXPECT_EQ(back.at("seq-a").task_group, "loading");
  EXPECT_NEAR(m.best_of_k.at("full").groups.at("aggregate").rmse.at("vx"), 1.0, 1e-12);
  EXPECT_EQ(m.best_of_k.at("full").groups.at("aggregate").samples, 1);
}

TEST(Metrics, NonFiniteValuesNameTheSample) {
  auto records = two_samples("full", 1.0);
  records[1].predicted[3][4] = NAN;
  auto e = error_of([&] { compute_metrics(records, action_stats()); });
  EXPECT_NE(e.find("sample 'b' (full): non-finite action at step 3, component arm_rate"), std::string::npos) << e;
}

TEST(Predictions, JsonlRoundTripAndErrors) {
  sensvla::testing::TempDir dir;
  auto records = two_samples("full", 1.0);
  std::string text;
  for (const auto& r : records) text += record_to_json(r).dump() + "\n";
  sensvla::testing::write_bytes(dir.path() + "/p.jsonl", text);
  auto back = read_predictions(dir.path() + "/p.jsonl");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].task_group, "driving");
  EXPECT_EQ(back[1].predicted, records[1].predicted);
  auto j = record_to_json(records[0]);
  j["predicted"][2].erase(j["predicted"][2].begin());
  sensvla::testing::write_bytes(dir.path() + "/bad.jsonl", text + j.dump() + "\n");
  auto e = error_of([&] { read_predictions(dir.path() + "/bad.jsonl"); });
  EXPECT_NE(e.find("bad.jsonl:3: predicted[2]: expected 6 numbers"), std::string::npos) << e;
  sensvla::testing::write_bytes(dir.path() + "/torn.jsonl", text + "{\"sample\": \n");
  EXPECT_NE(error_of([&] { read_predictions(dir.path() + "/torn.jsonl"); }).find("torn.jsonl:3: not valid JSON"),
            std::string::npos);
}

TEST(Report, TablesShowValuesAndRelativeChanges) {
  auto records = two_samples("full", 1.0);
  for (auto& r : two_samples("no-bev", 2.0)) records.push_back(r);
  auto base_json = metrics_to_json(compute_metrics(records, action_stats()));
  std::vector<PredictionRecord> better;
  for (auto& r : two_samples("full", 0.5)) better.push_back(r);
  for (auto& r : two_samples("no-bev", 0.75)) better.push_back(r);
  auto ours_json = metrics_to_json(compute_metrics(better, action_stats()));
  std::vector<ModelMetrics> models = {{"baseline", "base/metrics.json", &base_json},
                                      {"sensvla", "ours/metrics.json", &ours_json}};
  auto t1 = table1_markdown(models);
  EXPECT_NE(t1.find("| loading | baseline | 1.000 |"), std::string::npos) << t1;
  EXPECT_NE(t1.find("| loading | sensvla | 0.500 |"), std::string::npos) << t1;
  EXPECT_NE(t1.find("| loading | Δ vs baseline | -50.0 % |"), std::string::npos) << t1;
  auto t2 = table2_markdown(models);
  EXPECT_NE(t2.find("| no-bev |"), std::string::npos);
  EXPECT_NE(t2.find("| 2.00 |"), std::string::npos) << t2;   // baseline Δ×
  EXPECT_NE(t2.find("| 1.50 |"), std::string::npos) << t2;   // sensvla Δ×
  EXPECT_EQ(ablation_order(base_json), (std::vector<std::string>{"full", "no-bev"}));
  EXPECT_NE(per_step_markdown(models[0]).find("| 9 | 2.0 |"), std::string::npos);
  EXPECT_NE(table2_csv(models[0]).find("no-bev,"), std::string::npos);
  EXPECT_NE(per_step_csv(models[0]).find("full,loading,9,dx,0.1"), std::string::npos);
  // A model without no-bev (the baseline) listed first still gets the row, with dashes.
  nlohmann::json no_bev_json = base_json;
  no_bev_json["ablations"].erase("no-bev");
  std::vector<ModelMetrics> mixed = {{"baseline", "base/metrics.json", &no_bev_json},
                                     {"sensvla", "ours/metrics.json", &ours_json}};
  auto t2b = table2_markdown(mixed);
  EXPECT_NE(t2b.find("| no-bev | – | – | "), std::string::npos) << t2b;
  nlohmann::json broken = base_json;
  broken["ablations"]["full"]["groups"]["loading"].erase("fde");
  std::vector<ModelMetrics> bad = {{"b", "b/metrics.json", &broken}};
  EXPECT_NE(error_of([&] { table1_markdown(bad); })
                .find("b/metrics.json: missing key 'ablations.full.groups.loading.fde'"),
            std::string::npos);
  EXPECT_EQ(relative_change(0.72, 1.0), "-28.0 %");
  EXPECT_EQ(relative_change(1.0, 0.0), "n/a");
}

}  // namespace
}  // namespace sensvla::eval

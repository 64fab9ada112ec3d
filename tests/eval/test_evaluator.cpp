// `sensvla eval` end to end on hand-built recordings (tests/data fixtures)
// with tiny random checkpoints: the metrics it writes are the metrics of the
// predictions it writes; ground truth is the dataset's own chunks;
// predictions do not depend on the batch size; ablations act (and no-bev is
// skipped for the baseline); best-of-K; bad input fails with exit 2, one
// line, and no output directory.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "data/dataset.h"
#include "data_test_util.h"
#include "eval/evaluator.h"
#include "eval_fixture.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy_test_util.h"
#include "test_util.h"

namespace sensvla::eval {
namespace {

namespace fs = std::filesystem;
using sensvla::testing::error_of;

class EvaluatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    torch::set_num_threads(1);
    root_ = new sensvla::testing::TempDir();
    const auto fixture = testing::write_eval_fixture(root_->path());
    data_ = fixture.data, split_ = fixture.split, config_ = fixture.config, stats_ = fixture.stats;
    const policy::SaveOptions& so = fixture.save;
    auto baseline = policy::build_policy_model(config_, policy::ModelKind::Baseline, torch::kCPU);
    policy::save_policy_checkpoint(baseline, stats_, root_->path() + "/baseline", so);
    const std::string bev = policy::testing::write_tiny_bev(root_->path(), config_);
    auto sensvla = policy::build_policy_model(config_, policy::ModelKind::SensVLA, torch::kCPU, "", bev);
    policy::save_policy_checkpoint(sensvla, stats_, root_->path() + "/sensvla", so);
  }
  static void TearDownTestSuite() { delete root_; }

  static EvalOptions options(const std::string& model, const std::string& out) {
    EvalOptions o;
    o.checkpoint_dir = root_->path() + "/" + model;
    o.data_dir = data_;
    o.split_file = split_;
    o.out_dir = root_->path() + "/" + out;
    o.workers = 1;
    o.quiet = true;
    return o;
  }

  static nlohmann::json read_json(const std::string& path) {
    std::ifstream in(path);
    return nlohmann::json::parse(in);
  }

  static sensvla::testing::TempDir* root_;
  static std::string data_, split_;
  static Config config_;
  static NormStats stats_;
};
sensvla::testing::TempDir* EvaluatorTest::root_ = nullptr;
std::string EvaluatorTest::data_, EvaluatorTest::split_;
Config EvaluatorTest::config_;
NormStats EvaluatorTest::stats_;

// The numbers in metrics.json are exactly those recomputed from
// predictions.jsonl, the ground truth is the dataset's chunk of each
// sample, and the baseline gets every ablation but no-bev.
TEST_F(EvaluatorTest, MetricsAreThoseOfTheSavedPredictions) {
  auto o = options("baseline", "eval-baseline");
  o.save_predictions = true;
  const auto doc = evaluate(o);
  const std::string out = o.out_dir;
  for (const char* f : {"metrics.json", "report.md", "table1.csv", "table2.csv", "per_step.csv", "predictions.jsonl"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  const auto metrics = read_json(out + "/metrics.json");
  EXPECT_EQ(metrics["model"], "baseline");
  EXPECT_EQ(metrics["ablations"].size(), 4u);
  EXPECT_FALSE(metrics["ablations"].contains("no-bev"));
  EXPECT_EQ(metrics["ablations"]["full"]["delta_x"].get<double>(), 1.0);

  const auto records = read_predictions(out + "/predictions.jsonl");
  const int64_t samples = metrics["samples"].get<int64_t>();
  ASSERT_GE(samples, 8);
  EXPECT_EQ(static_cast<int64_t>(records.size()), samples * 4);
  const auto recomputed = metrics_to_json(compute_metrics(records, stats_.action));
  for (const auto& [name, a] : recomputed["ablations"].items()) {
    EXPECT_DOUBLE_EQ(a["agg_z"].get<double>(), metrics["ablations"][name]["agg_z"].get<double>()) << name;
    for (const char* g : {"aggregate", "loading", "driving"}) {
      ASSERT_TRUE(metrics["ablations"][name]["groups"].contains(g)) << name << " " << g;
      for (const auto& [key, v] : a["groups"][g]["rmse"].items())
        EXPECT_DOUBLE_EQ(v.get<double>(), metrics["ablations"][name]["groups"][g]["rmse"][key].get<double>());
      EXPECT_DOUBLE_EQ(a["groups"][g]["fde"].get<double>(), metrics["ablations"][name]["groups"][g]["fde"].get<double>());
    }
  }

  // Ground truth = the indexed physical chunk of that (sequence, t0).
  data::DatasetOptions dopt;
  dopt.dir = data_;
  dopt.config = config_.data;
  dopt.split_file = split_;
  dopt.quiet = true;
  data::Dataset dataset(dopt);
  std::map<std::string, const float*> truth;
  for (const auto& ref : dataset.samples(data::Split::Test)) {
    const auto& s = dataset.sequences()[ref.sequence];
    truth[sample_id(s.name, ref.t0)] = s.kept_actions.data() + ref.kept * kChunk * kActionDim;
  }
  EXPECT_EQ(static_cast<int64_t>(truth.size()), samples);
  for (const auto& r : records) {
    ASSERT_TRUE(truth.count(r.sample)) << r.sample;
    const float* t = truth[r.sample];
    for (int k = 0; k < kChunk; ++k)
      for (int d = 0; d < kActionDim; ++d)
        EXPECT_NEAR(r.ground_truth[k][d], t[k * kActionDim + d], 1e-5 * (1 + std::abs(t[k * kActionDim + d])));
    EXPECT_EQ(r.task_group, r.sequence == "seq_2" ? "loading" : "driving");
  }
  // An ablation changes the predictions (no-cam removes every image token).
  std::map<std::string, Chunk> full;
  for (const auto& r : records)
    if (r.ablation == "full") full[r.sample] = r.predicted;
  double change = 0;
  for (const auto& r : records)
    if (r.ablation == "no-cam") change += std::abs(r.predicted[0][0] - full[r.sample][0][0]);
  EXPECT_GT(change, 1e-4);
}

// Predictions depend on (seed, sample position, draw), not on how samples are batched.
TEST_F(EvaluatorTest, PredictionsDoNotDependOnTheBatchSize) {
  std::vector<std::vector<PredictionRecord>> runs;
  for (int batch : {1, 3}) {
    auto o = options("sensvla", "eval-batch-" + std::to_string(batch));
    o.batch_size = batch;
    o.max_samples = 5;
    o.ablations = {"full", "no-bev"};
    o.save_predictions = true;
    evaluate(o);
    runs.push_back(read_predictions(o.out_dir + "/predictions.jsonl"));
  }
  ASSERT_EQ(runs[0].size(), 10u);
  ASSERT_EQ(runs[1].size(), 10u);
  double bev_effect = 0;
  for (size_t i = 0; i < runs[0].size(); ++i) {
    EXPECT_EQ(runs[0][i].sample, runs[1][i].sample);
    for (int k = 0; k < kChunk; ++k)
      for (int d = 0; d < kActionDim; ++d)
        EXPECT_NEAR(runs[0][i].predicted[k][d], runs[1][i].predicted[k][d], 1e-4 * (1 + std::abs(runs[0][i].predicted[k][d])));
    if (i >= 5) bev_effect += std::abs(runs[0][i].predicted[0][0] - runs[0][i - 5].predicted[0][0]);
  }
  EXPECT_GT(bev_effect, 1e-5) << "no-bev must change a sensvla prediction";
}

// The default path (each batch read once, every ablation derived from it,
// BEV tokens computed once) predicts what the reference path predicts: one
// pass per ablation, the ablation applied in the data pipeline.
TEST_F(EvaluatorTest, SharedBatchPathMatchesThePerAblationReference) {
  for (const char* model : {"sensvla", "baseline"}) {
    std::vector<std::vector<PredictionRecord>> runs;
    for (bool reference : {false, true}) {
      auto o = options(model, std::string("eval-path-") + model + (reference ? "-ref" : "-fast"));
      o.max_samples = 6;
      o.batch_size = 3;
      o.reference_path = reference;
      o.save_predictions = true;
      evaluate(o);
      runs.push_back(read_predictions(o.out_dir + "/predictions.jsonl"));
    }
    ASSERT_EQ(runs[0].size(), runs[1].size()) << model;
    ASSERT_EQ(runs[0].size(), std::string(model) == "sensvla" ? 30u : 24u);
    for (size_t i = 0; i < runs[0].size(); ++i) {
      ASSERT_EQ(runs[0][i].sample, runs[1][i].sample);
      ASSERT_EQ(runs[0][i].ablation, runs[1][i].ablation);
      for (int k = 0; k < kChunk; ++k)
        for (int d = 0; d < kActionDim; ++d)
          EXPECT_NEAR(runs[0][i].predicted[k][d], runs[1][i].predicted[k][d],
                      1e-4 * (1 + std::abs(runs[1][i].predicted[k][d])))
              << model << " " << runs[0][i].ablation << " " << runs[0][i].sample;
    }
  }
}

// K draws: the headline is draw 0 (the executed chunk), the draw mean and
// best-of-K come beside it; best-of-K is never worse than draw 0, and the
// headline equals a one-draw run's, whatever K.
TEST_F(EvaluatorTest, DrawsReportTheExecutedDrawAndTheDrawMean) {
  auto o = options("baseline", "eval-k3");
  o.draws = 3;
  o.max_samples = 6;
  o.ablations = {"full"};
  const auto doc = evaluate(o);
  ASSERT_TRUE(doc.contains("best_of_k"));
  ASSERT_TRUE(doc.contains("draw_mean"));
  EXPECT_EQ(doc["draws"], 3);
  EXPECT_EQ(doc["headline"], "draw 0 (the executed draw)");
  EXPECT_EQ(doc["scored_split"], "test");
  EXPECT_EQ(doc["scored_sequences"], (nlohmann::json{"seq_2", "seq_3"}));
  EXPECT_EQ(doc["ablations"]["full"]["groups"]["aggregate"]["samples"], 6);
  EXPECT_EQ(doc["draw_mean"]["full"]["groups"]["aggregate"]["samples"], 6);
  EXPECT_LE(doc["best_of_k"]["full"]["agg_z"].get<double>(), doc["ablations"]["full"]["agg_z"].get<double>() + 1e-12);
  EXPECT_NE(doc["draw_mean"]["full"]["agg_z"].get<double>(), doc["ablations"]["full"]["agg_z"].get<double>());
  // Per-sequence sums add up to the aggregate.
  int64_t records = 0;
  for (const auto& [seq, sums] : doc["ablations"]["full"]["per_sequence"].items()) records += sums["records"].get<int64_t>();
  EXPECT_EQ(records, 6);
  auto one = o;
  one.draws = 1;
  one.out_dir += "-one";
  const auto single = evaluate(one);
  EXPECT_DOUBLE_EQ(single["ablations"]["full"]["agg_z"].get<double>(), doc["ablations"]["full"]["agg_z"].get<double>());
  EXPECT_FALSE(single.contains("draw_mean"));
  // Another seed gives other draws.
  o.seed = 1234;
  o.out_dir += "-seed";
  const auto other = evaluate(o);
  EXPECT_NE(other["ablations"]["full"]["agg_z"].get<double>(), doc["ablations"]["full"]["agg_z"].get<double>());
  // The CLI prints both views.
  auto r = sensvla::testing::run(sensvla::testing::sensvla_binary() + " eval --quiet --workers 1 --draws 2 --max-samples 2" +
                                 " --ablations full --checkpoint " + root_->path() + "/baseline --data " + data_ +
                                 " --split " + split_ + " --out " + root_->path() + "/eval-cli-k2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("headline: draw 0, the executed draw"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mean of the 2 draws"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("test samples of 2 sequences"), std::string::npos) << r.out;
}

// Bad input through the CLI: exit 2, one line naming what is wrong, no output directory.
TEST_F(EvaluatorTest, BadInputFailsCleanly) {
  const std::string bin = sensvla::testing::sensvla_binary();
  auto expect_bad = [&](const std::string& args, const std::string& needle) {
    const std::string out = root_->path() + "/bad-out";
    auto r = sensvla::testing::run(bin + " eval --quiet --workers 1 --out " + out + " " + args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << args;
  };
  const std::string ok = " --checkpoint " + root_->path() + "/baseline --split " + split_;
  // A checkpoint whose statistics are not those of this data (another split).
  const std::string other_split = root_->path() + "/other-split.json";
  sensvla::testing::write_bytes(other_split, R"({"train": ["seq_0", "seq_2"], "val": [], "test": ["seq_1", "seq_3"]})");
  expect_bad("--checkpoint " + root_->path() + "/baseline --data " + data_ + " --split " + other_split,
             "norm_stats.");
  // No recordings.
  fs::create_directories(root_->path() + "/empty");
  expect_bad(ok + " --data " + root_->path() + "/empty", "empty");
  // A split that leaves nothing to test on (a train/val file of an older run).
  const std::string no_test = root_->path() + "/no-test.json";
  sensvla::testing::write_bytes(no_test, R"({"train": ["seq_0", "seq_1"], "val": ["seq_2", "seq_3"]})");
  expect_bad("--checkpoint " + root_->path() + "/baseline --data " + data_ + " --split " + no_test,
             "no usable test samples (the split has no test sequences");
  expect_bad(ok + " --data " + data_ + " --on val", "no usable val samples");
  expect_bad(ok + " --data " + data_ + " --on train", "--on");
  expect_bad(ok + " --data " + data_ + " --ablations full,no-lidar", "no-lidar");
  expect_bad(ok + " --data " + data_ + " --draws 0", "--draws");
  expect_bad("--checkpoint " + root_->path() + "/missing --data " + data_, "missing");

  // The statistics check can be waived for data the model was not trained on.
  auto r = sensvla::testing::run(bin + " eval --quiet --workers 1 --json --max-samples 2 --ablations full --allow-other-data" +
                                 " --checkpoint " + root_->path() + "/baseline --data " + data_ + " --split " +
                                 other_split + " --out " + root_->path() + "/other-data");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_NE(doc["norm_stats"].get<std::string>().find("differ"), std::string::npos);
  EXPECT_TRUE(fs::exists(root_->path() + "/other-data/report.md"));
}

}  // namespace
}  // namespace sensvla::eval

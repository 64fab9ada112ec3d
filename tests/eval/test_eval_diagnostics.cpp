// `sensvla eval`'s diagnostics (metrics.json "diagnostics", report.md
// "Diagnostics") on hand-built recordings with a tiny sensVLA checkpoint
// whose BEV gate is set away from 0 before saving: the gate reported is
// tanh of the parameter in weights.safetensors; the BEV attention share of
// each layer is in [0, 1] (0 for vlm, 1 for bev layers, strictly between
// for both); the per-phase errors partition the samples and their squared
// errors add up to the aggregate's; the baseline reports no gate.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/format.h"
#include "core/safetensors.h"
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

class DiagnosticsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    torch::set_num_threads(1);
    root_ = new sensvla::testing::TempDir();
    const auto fixture = testing::write_eval_fixture(root_->path());
    data_ = fixture.data, split_ = fixture.split, config_ = fixture.config;
    const NormStats& stats = fixture.stats;
    const policy::SaveOptions& so = fixture.save;
    const std::string bev = policy::testing::write_tiny_bev(root_->path(), config_);
    auto sensvla = policy::build_policy_model(config_, policy::ModelKind::SensVLA, torch::kCPU, "", bev);
    {
      torch::NoGradGuard ng;
      for (auto& item : sensvla->named_parameters()) {
        const std::string& name = item.key();
        if (name.size() > 5 && name.compare(name.size() - 5, 5, ".gate") == 0) item.value().fill_(0.37);
      }
    }
    policy::save_policy_checkpoint(sensvla, stats, root_->path() + "/sensvla", so);
    auto baseline = policy::build_policy_model(config_, policy::ModelKind::Baseline, torch::kCPU);
    policy::save_policy_checkpoint(baseline, stats, root_->path() + "/baseline", so);
  }
  static void TearDownTestSuite() { delete root_; }

  static nlohmann::json run(const std::string& model) {
    EvalOptions o;
    o.checkpoint_dir = root_->path() + "/" + model;
    o.data_dir = data_;
    o.split_file = split_;
    o.out_dir = root_->path() + "/eval-" + model;
    o.workers = 1;
    o.quiet = true;
    o.max_samples = 6;
    o.batch_size = 3;
    o.ablations = {"full", "no-bev"};
    evaluate(o);
    std::ifstream in(o.out_dir + "/metrics.json");
    return nlohmann::json::parse(in);
  }

  static sensvla::testing::TempDir* root_;
  static std::string data_, split_;
  static Config config_;
};
sensvla::testing::TempDir* DiagnosticsTest::root_ = nullptr;
std::string DiagnosticsTest::data_, DiagnosticsTest::split_;
Config DiagnosticsTest::config_;

TEST_F(DiagnosticsTest, GatesAttentionSharesAndPhases) {
  const auto m = run("sensvla");
  ASSERT_TRUE(m.contains("diagnostics"));
  const auto& layers = m["diagnostics"]["layers"];
  ASSERT_EQ(layers.size(), config_.expert.cross_sources.size());
  const auto weights = SafetensorsFile::open(root_->path() + "/sensvla/" + policy::kWeightsFile);
  int gated = 0;
  for (const auto& l : layers) {
    const int i = l["layer"].get<int>();
    const std::string source = l["source"].get<std::string>();
    EXPECT_EQ(source, config_.expert.cross_sources[i - 1]);
    const std::string key = "expert.layers." + std::to_string(i) + ".gate";
    if (source == "bev") {
      ++gated;
      const double g = weights->tensor(key).to(torch::kDouble).item<double>();
      EXPECT_NEAR(g, 0.37, 1e-6);
      EXPECT_DOUBLE_EQ(l["gate"].get<double>(), std::tanh(g)) << key;
    } else {
      EXPECT_TRUE(l["gate"].is_null()) << key;
      EXPECT_FALSE(weights->contains(key));
    }
    ASSERT_TRUE(l["bev_attention_share"].is_number()) << i;
    const double share = l["bev_attention_share"].get<double>();
    EXPECT_GE(share, 0.0);
    EXPECT_LE(share, 1.0 + 1e-9);
    if (source == "vlm") {
      EXPECT_EQ(share, 0.0);
    } else if (source == "bev") {
      EXPECT_NEAR(share, 1.0, 1e-5);
    } else {
      EXPECT_GT(share, 0.0);
      EXPECT_LT(share, 1.0);
    }
  }
  EXPECT_EQ(gated, 1);

  // Per phase: the groups partition the samples of each ablation; squared errors add up.
  const auto& phases = m["diagnostics"]["phases"];
  for (const char* ablation : {"full", "no-bev"}) {
    ASSERT_TRUE(phases.contains(ablation)) << ablation;
    const auto& all = m["ablations"][ablation]["groups"]["aggregate"];
    const int64_t n = all["samples"].get<int64_t>();
    EXPECT_EQ(n, 6);
    int64_t samples = 0;
    double se_vx = 0;
    for (const auto& [phase, g] : phases[ablation].items()) {
      samples += g["samples"].get<int64_t>();
      se_vx += g["se"][0].get<double>();
    }
    EXPECT_EQ(samples, n) << ablation;
    const double rmse = all["rmse"]["vx"].get<double>();
    EXPECT_NEAR(se_vx, rmse * rmse * double(n) * kChunk, 1e-9 * (1 + se_vx)) << ablation;
  }
  // The fixtures' prompt ("load the truck") is no simulator prompt: its phase is unknown.
  EXPECT_TRUE(phases["full"].contains("unknown"));

  std::ifstream in(root_->path() + "/eval-sensvla/report.md");
  const std::string report((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(report.find("## Diagnostics"), std::string::npos);
  EXPECT_NE(report.find("| sensvla | 2 | bev | " + format_fixed(std::tanh(double(0.37f)), 4)), std::string::npos)
      << report;
}

TEST_F(DiagnosticsTest, BaselineHasNoGateAndNoBevAttention) {
  const auto m = run("baseline");
  for (const auto& l : m["diagnostics"]["layers"]) {
    EXPECT_EQ(l["source"], "vlm");
    EXPECT_TRUE(l["gate"].is_null());
    EXPECT_EQ(l["bev_attention_share"].get<double>(), 0.0);
  }
  EXPECT_FALSE(m["diagnostics"]["phases"].contains("no-bev"));
}

}  // namespace
}  // namespace sensvla::eval

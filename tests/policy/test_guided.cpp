// The guided (real-time chunking) act() on a saved tiny baseline checkpoint:
// the new chunk's frozen steps land on the previous chunk's plan, its
// boundary joins the plan's continuation, prefix_steps = 0 is the plain
// act() bit for bit, and a malformed Guidance is a one-line BadInput.
//
// The scenario: chunk P comes from observation 1; the next observation
// (2) is one step S later, so the plan at the new chunk's step k is P's
// step k + 1. Distances are in z units (per-component action std).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy/policy.h"
#include "policy_test_util.h"

namespace sensvla::policy {
namespace {

using sensvla::testing::TempDir;
using testing::sample_observation;

struct GuidedPolicy : ::testing::Test {
  static void SetUpTestSuite() {
    tmp = new TempDir;
    auto config = testing::tiny_config(testing::write_tiny_vlm(tmp->path()));
    auto model = build_policy_model(config, ModelKind::Baseline, torch::kCPU);
    torch::NoGradGuard ng;  // open the LoRA adapters as the API tests do
    for (auto& [n, p] : model->policy_parameters())
      if (n.find("lora_B") != std::string::npos) p.normal_(0, 0.02);
    save_policy_checkpoint(model, testing::tiny_stats(), tmp->path() + "/ckpt");
  }
  static void TearDownTestSuite() { delete tmp; }
  static TempDir* tmp;
  std::string dir() const { return tmp->path() + "/ckpt"; }
};
TempDir* GuidedPolicy::tmp = nullptr;

// Rows [from, from + n) of a chunk, flattened.
std::vector<float> rows(const ActionChunk& c, int64_t from, int64_t n) {
  return {c.values.begin() + from * kActionDim, c.values.begin() + (from + n) * kActionDim};
}

// max over steps [0, n) and components of |a(k) − b(k + shift)| / std.
double z_distance(const ActionChunk& a, const ActionChunk& b, int64_t from, int64_t n, int64_t shift) {
  const auto st = testing::tiny_stats().action;
  double m = 0;
  for (int64_t k = from; k < from + n; ++k)
    for (int d = 0; d < kActionDim; ++d)
      m = std::max(m, std::abs(a.at(k, d) - b.at(k + shift, d)) / st.std[static_cast<size_t>(d)]);
  return m;
}

TEST_F(GuidedPolicy, FrozenStepsLandOnThePlanAndTheBoundaryJoinsIt) {
  auto policy = Policy::load(dir());
  const auto plan = policy.act(sample_observation(10, 1));
  const auto obs = sample_observation(10, 2);
  const auto free = policy.act(obs);
  const int d = 3;
  Guidance g;
  g.prefix_steps = d;
  g.prefix = rows(plan, 1, d);
  const auto guided = policy.act(obs, Ablation{}, g);
  ASSERT_EQ(guided.steps, 10);
  for (float v : guided.values) ASSERT_TRUE(std::isfinite(v));
  const double miss_guided = z_distance(guided, plan, 0, d, 1), miss_free = z_distance(free, plan, 0, d, 1);
  std::printf("frozen steps vs plan (z, max): guided %.4f, unguided %.4f\n", miss_guided, miss_free);
  // Measured (1 thread, CPU): guided 0.092 z, unguided 5.0 z (ratio 0.018).
  EXPECT_LT(miss_guided, 0.15);
  EXPECT_LT(miss_guided, 0.05 * miss_free);

  // With the continuation as the soft steps' target, the first step the
  // new chunk executes (step d) lands nearer the plan than unguided.
  g.prefix = rows(plan, 1, d + g.soft_steps);
  const auto joined = policy.act(obs, Ablation{}, g);
  const double jump_guided = z_distance(joined, plan, d, 1, 1), jump_free = z_distance(free, plan, d, 1, 1);
  std::printf("boundary jump at step %d (z, max): guided %.4f, unguided %.4f\n", d, jump_guided, jump_free);
  // Measured: 0.47 z against 2.10 z unguided (ratio 0.23).
  EXPECT_LT(jump_guided, 0.4 * jump_free);
  EXPECT_LT(z_distance(joined, plan, 0, d, 1), 0.15);
  // Deterministic like act(): same inputs, same chunk.
  EXPECT_EQ(policy.act(obs, Ablation{}, g).values, joined.values);
}

TEST_F(GuidedPolicy, NoPrefixIsThePlainActBitForBit) {
  auto policy = Policy::load(dir());
  const auto obs = sample_observation(10, 3);
  Guidance none;
  none.prefix = {NAN};  // not read when prefix_steps == 0
  EXPECT_EQ(policy.act(obs, Ablation{}, none).values, policy.act(obs).values);
  const auto no_cam = parse_ablation("no-cam");
  EXPECT_EQ(policy.act(obs, no_cam, none).values, policy.act(obs, no_cam).values);
}

TEST_F(GuidedPolicy, MalformedGuidanceIsAOneLineBadInput) {
  auto policy = Policy::load(dir());
  const auto obs = sample_observation(10, 4);
  auto error = [&](const Guidance& g) -> std::string {
    try {
      policy.act(obs, Ablation{}, g);
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), Error::Kind::BadInput);
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
      return e.what();
    }
    return "";
  };
  Guidance g;
  g.prefix_steps = 2;
  g.prefix.assign(11, 0.0f);
  EXPECT_NE(error(g).find("guidance.prefix: 11 floats, expected prefix_steps x 6 = 12 (up to 24"), std::string::npos);
  g.prefix.assign(6, 0.0f);
  EXPECT_NE(error(g).find("guidance.prefix: 6 floats"), std::string::npos);
  g.prefix.assign(30, 0.0f);  // more rows than frozen + soft steps
  EXPECT_NE(error(g).find("guidance.prefix: 30 floats"), std::string::npos);
  g.prefix.assign(12, 0.0f);
  g.prefix[7] = NAN;
  EXPECT_NE(error(g).find("guidance.prefix[7]: not finite"), std::string::npos);
  g.prefix[7] = 0;
  g.beta = 0;
  EXPECT_NE(error(g).find("guidance.beta"), std::string::npos);
  g.beta = 5;
  g.soft_steps = -1;
  EXPECT_NE(error(g).find("guidance.soft_steps: -1"), std::string::npos);
  g.soft_steps = 2;
  g.prefix_steps = 11;
  g.prefix.assign(66, 0.0f);
  EXPECT_NE(error(g).find("guidance.prefix_steps: 11, expected 0..10"), std::string::npos);
  g.prefix_steps = -1;
  EXPECT_NE(error(g).find("guidance.prefix_steps: -1"), std::string::npos);
  g.prefix_steps = 10;  // the whole chunk frozen is allowed
  g.prefix.assign(60, 0.0f);
  EXPECT_EQ(error(g), "");
}

}  // namespace
}  // namespace sensvla::policy

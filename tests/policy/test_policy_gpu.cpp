// CUDA checks (label gpu; skipped without a CUDA device): the expert and
// the whole Policy give the CPU's results on the GPU (float32), the
// all-masked attention rows stay finite under the fused kernels, and the
// bf16 backbone path runs.
#include <gtest/gtest.h>
#include <torch/cuda.h>

#include "policy/checkpoint.h"
#include "policy/expert.h"
#include "policy/model.h"
#include "policy/policy.h"
#include "policy_test_util.h"

namespace sensvla::policy {
namespace {

using sensvla::testing::TempDir;

#define REQUIRE_CUDA() \
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device"

TEST(PolicyGpu, ExpertMatchesCpuWithMaskedBev) {
  REQUIRE_CUDA();
  ExpertConfig c;
  c.width = 64;
  c.heads = 4;
  c.dropout = 0;
  c.time_embed_dim = 32;
  std::vector<CrossSource> s = {CrossSource::Vlm, CrossSource::Bev, CrossSource::Both, CrossSource::Both};
  ActionExpert e(c, s, 10);
  e->eval();
  for (auto& p : e->parameters()) p.data().normal_(0, 0.1);
  ExpertContext ctx;
  ctx.context = torch::randn({2, 9, 64});
  ctx.bev = torch::randn({2, 5, 64});
  ctx.bev_mask = torch::ones({2, 5}, torch::kBool);
  ctx.bev_mask[1].fill_(false);
  auto x = torch::randn({2, 10, 6}), t = torch::rand({2});
  torch::NoGradGuard ng;
  auto cpu = e->forward(x, t, e->prepare(ctx));
  e->to(torch::kCUDA);
  ExpertContext g{ctx.context.cuda(), {}, ctx.bev.cuda(), ctx.bev_mask.cuda()};
  auto gpu = e->forward(x.cuda(), t.cuda(), e->prepare(g)).cpu();
  EXPECT_TRUE(torch::isfinite(gpu).all().item<bool>());
  EXPECT_TRUE(torch::allclose(cpu, gpu, 1e-3, 1e-3)) << (cpu - gpu).abs().max();
}

TEST(PolicyGpu, PolicyOnCudaMatchesCpu) {
  REQUIRE_CUDA();
  TempDir tmp;
  auto config = testing::tiny_config(testing::write_tiny_vlm(tmp.path()));
  config.train.bf16 = false;  // compare in float32
  auto model = build_policy_model(config, ModelKind::Baseline, torch::kCPU);
  save_policy_checkpoint(model, testing::tiny_stats(), tmp.path() + "/ckpt");
  auto obs = testing::sample_observation(10, 1);
  auto cpu = Policy::load(tmp.path() + "/ckpt", "cpu").act(obs);
  auto gpu = Policy::load(tmp.path() + "/ckpt", "cuda").act(obs);
  ASSERT_EQ(cpu.values.size(), gpu.values.size());
  for (size_t i = 0; i < cpu.values.size(); ++i) EXPECT_NEAR(cpu.values[i], gpu.values[i], 1e-2) << i;
}

TEST(PolicyGpu, Bf16BackboneRuns) {
  REQUIRE_CUDA();
  TempDir tmp;
  auto config = testing::tiny_config(testing::write_tiny_vlm(tmp.path()));
  config.train.bf16 = true;
  auto model = build_policy_model(config, ModelKind::Baseline, torch::kCPU);
  save_policy_checkpoint(model, testing::tiny_stats(), tmp.path() + "/ckpt");
  auto chunk = Policy::load(tmp.path() + "/ckpt", "cuda").act(testing::sample_observation(10, 2));
  for (float v : chunk.values) EXPECT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace sensvla::policy

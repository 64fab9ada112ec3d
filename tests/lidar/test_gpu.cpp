// CUDA checks of the lidar path (label gpu): the tensor-op pillariser on the
// device against the CPU fast path, and encoder + BEV tokens on the device
// against the CPU. Each test skips when no CUDA device is present.
#include <gtest/gtest.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include "lidar/bev_tokens.h"
#include "lidar/encoder.h"
#include "lidar/pillars.h"
#include "lidar_test_util.h"

namespace sensvla::lidar {
namespace {

using testing::expect_same_pillars;
using testing::random_cloud;
using testing::small_lidar_config;

TEST(LidarGpu, TensorPillariserOnCudaMatchesCpu) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  auto config = small_lidar_config(4, 300);
  Pillariser pillariser(config);
  auto points = random_cloud(config, 20000, 5);
  auto batch = torch::randint(0, 3, {20000}, torch::kInt64);
  auto cpu = pillariser.run_cpu(points, batch, 3);
  auto gpu = pillariser.run_tensor(points.cuda(), batch.cuda(), 3);
  EXPECT_TRUE(gpu.features.is_cuda());
  expect_same_pillars(gpu, cpu);
}

TEST(LidarGpu, EncoderAndTokensOnCudaMatchCpu) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  torch::NoGradGuard no_grad;
  // Full float32 on the device: TF32 convolutions would differ by ~1e-3.
  at::globalContext().setAllowTF32CuDNN(false);
  at::globalContext().setAllowTF32CuBLAS(false);
  Config config;
  config.lidar = small_lidar_config();
  config.expert.width = 32;
  config.expert.heads = 4;
  PointPillarsEncoder encoder(config.lidar);
  BevTokenizer tokenizer(config);
  encoder->freeze();
  tokenizer->eval();
  Pillariser pillariser(config.lidar);
  auto points = random_cloud(config.lidar, 5000, 6);
  auto cpu_tokens = tokenizer->forward(encoder->forward(pillariser.run_cpu(points)));
  encoder->to(torch::kCUDA);
  tokenizer->to(torch::kCUDA);
  auto gpu_tokens = tokenizer->forward(encoder->forward(pillariser.run(points.cuda())));
  EXPECT_TRUE(torch::allclose(gpu_tokens.cpu(), cpu_tokens, 1e-3, 1e-3));
}

}  // namespace
}  // namespace sensvla::lidar

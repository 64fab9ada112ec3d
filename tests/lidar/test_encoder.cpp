// PointPillars encoder: PFN masking and permutation invariance against a
// naive per-pillar loop, BatchNorm statistics from real points only, scatter
// placement, neck shape and channel order, strict load/save, and the frozen
// encoder staying bit-identical through a policy training step.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/config.h"
#include "core/safetensors.h"
#include "lidar/bev_tokens.h"
#include "lidar/encoder.h"
#include "lidar/encoder_io.h"
#include "lidar/pillars.h"
#include "lidar_test_util.h"
#include "test_util.h"

namespace sensvla::lidar {
namespace {

using sensvla::testing::error_of;
using sensvla::testing::TempDir;
using testing::random_cloud;
using testing::small_lidar_config;

// Random pillar inputs: P pillars of 1..M real points, padded rows zero.
Pillars random_pillars(int64_t p, int64_t m, int64_t batch, int64_t ny, int64_t nx, uint64_t seed) {
  torch::manual_seed(seed);
  Pillars out;
  out.batch_size = batch;
  out.num_points = torch::randint(1, m + 1, {p}, torch::kInt64);
  auto real = torch::arange(m).unsqueeze(0) < out.num_points.unsqueeze(1);
  out.features = torch::randn({p, m, kPillarFeatures}) * real.unsqueeze(2);
  auto cells = std::get<0>(torch::randperm(batch * ny * nx, torch::kInt64).slice(0, 0, p).sort());
  auto b = torch::div(cells, ny * nx, "floor"), rest = cells.remainder(ny * nx);
  out.coords = torch::stack({b, torch::div(rest, nx, "floor"), rest.remainder(nx)}, 1);
  return out;
}

// Random BatchNorm statistics so eval-mode normalisation is not the identity.
void randomise_norms(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& item : module.named_buffers(true)) {
    if (item.key().find("running_mean") != std::string::npos) item.value().normal_(0, 0.5);
    if (item.key().find("running_var") != std::string::npos) item.value().uniform_(0.5, 2.0);
  }
  for (auto& item : module.named_parameters(true)) {
    if (item.key().find("norm.bias") != std::string::npos) item.value().normal_(0, 0.5);
  }
}

// max over real points of relu(bn(W x)), one pillar and one point at a time.
torch::Tensor naive_pfn(PfnLayerImpl& pfn, const Pillars& p) {
  auto w = pfn.linear->weight;
  auto scale = pfn.norm->weight / torch::sqrt(pfn.norm->running_var + 1e-3);
  auto shift = pfn.norm->bias - pfn.norm->running_mean * scale;
  auto out = torch::empty({p.features.size(0), w.size(0)});
  for (int64_t i = 0; i < p.features.size(0); ++i) {
    auto best = torch::full({w.size(0)}, -std::numeric_limits<float>::infinity());
    for (int64_t j = 0; j < p.num_points[i].item<int64_t>(); ++j) {
      auto y = torch::relu(torch::mv(w, p.features[i][j]) * scale + shift);
      best = torch::maximum(best, y);
    }
    out[i] = best;
  }
  return out;
}

TEST(Encoder, PfnMatchesNaiveLoopAndIgnoresPadding) {
  torch::NoGradGuard no_grad;
  PfnLayer pfn(kPillarFeatures, 16);
  randomise_norms(*pfn);
  pfn->eval();
  auto pillars = random_pillars(50, 6, 1, 8, 8, 1);
  auto expected = naive_pfn(*pfn, pillars);
  auto out = pfn->forward(pillars.features, pillars.num_points);
  EXPECT_TRUE(torch::allclose(out, expected, 1e-5, 1e-5));
  // Garbage in the padded rows (huge values would win any unmasked max).
  auto real = torch::arange(6).unsqueeze(0) < pillars.num_points.unsqueeze(1);
  auto garbage = pillars.features + torch::randn_like(pillars.features) * 1e4 * real.logical_not().unsqueeze(2);
  EXPECT_TRUE(torch::equal(pfn->forward(garbage, pillars.num_points), out));
}

TEST(Encoder, PfnIsPermutationInvariantWithinAPillar) {
  torch::NoGradGuard no_grad;
  PfnLayer pfn(kPillarFeatures, 16);
  randomise_norms(*pfn);
  auto pillars = random_pillars(40, 8, 1, 8, 8, 2);
  auto shuffled = pillars.features.clone();
  for (int64_t i = 0; i < 40; ++i) {
    int64_t n = pillars.num_points[i].item<int64_t>();
    auto perm = torch::randperm(n, torch::kInt64);
    shuffled[i].slice(0, 0, n) = pillars.features[i].index_select(0, perm);
  }
  for (bool training : {false, true}) {
    pfn->train(training);
    auto a = pfn->forward(pillars.features, pillars.num_points);
    auto b = pfn->forward(shuffled, pillars.num_points);
    EXPECT_TRUE(torch::allclose(a, b, 1e-5, 1e-5)) << "training " << training;
  }
}

TEST(Encoder, BatchNormStatisticsComeFromRealPointsOnly) {
  torch::NoGradGuard no_grad;
  PfnLayer pfn(kPillarFeatures, 8);
  pfn->train();
  auto pillars = random_pillars(30, 5, 1, 8, 8, 3);
  pfn->forward(pillars.features, pillars.num_points);
  // Expected update: momentum 0.01 towards the mean of W x over real rows.
  auto real = (torch::arange(5).unsqueeze(0) < pillars.num_points.unsqueeze(1)).view({-1});
  auto rows = pillars.features.view({-1, kPillarFeatures}).index({real});
  auto mean = torch::matmul(rows, pfn->linear->weight.t()).mean(0);
  EXPECT_TRUE(torch::allclose(pfn->norm->running_mean, 0.01 * mean, 1e-6, 1e-6));
}

TEST(Encoder, ScatterPlacesEachPillarAtItsCell) {
  torch::NoGradGuard no_grad;
  auto config = small_lidar_config();
  PointPillarsEncoder encoder(config);
  auto pillars = random_pillars(100, 4, 2, config.grid_y(), config.grid_x(), 4);
  auto features = torch::randn({100, 8});
  auto canvas = encoder->scatter(features, pillars.coords, 2);
  ASSERT_EQ(canvas.sizes(), (std::vector<int64_t>{2, 8, config.grid_y(), config.grid_x()}));
  auto expected = torch::zeros_like(canvas);
  for (int64_t i = 0; i < 100; ++i) {
    auto c = pillars.coords[i];
    expected.select(0, c[0].item<int64_t>()).select(1, c[1].item<int64_t>()).select(1, c[2].item<int64_t>()) =
        features[i];
  }
  EXPECT_TRUE(torch::equal(canvas, expected));
}

TEST(Encoder, NeckConcatenatesLevelsInOrder) {
  torch::NoGradGuard no_grad;
  auto config = load_config(sensvla::testing::source_path("configs/tiny.toml"));
  PointPillarsEncoder encoder(config.lidar);
  randomise_norms(*encoder);
  encoder->eval();
  auto shape = encoder->shape();
  EXPECT_EQ(shape.channels, 96);
  EXPECT_EQ(shape.height, 32);
  EXPECT_EQ(shape.width, 64);
  auto canvas = torch::randn({2, config.lidar.pfn_channels, config.lidar.grid_y(), config.lidar.grid_x()});
  auto levels = encoder->backbone_2d->levels(canvas);
  auto bev = encoder->backbone_2d->forward(canvas);
  ASSERT_EQ(bev.sizes(), (std::vector<int64_t>{2, 96, 32, 64}));
  int64_t at = 0;
  for (const auto& level : levels) {
    EXPECT_TRUE(torch::equal(bev.slice(1, at, at + level.size(1)), level));
    at += level.size(1);
  }
  // The order through the weights: with deblock 1's transposed conv zeroed,
  // channels 32..63 become the constant relu(BN(0)) and the rest stay.
  encoder->backbone_2d->deblocks->at<torch::nn::SequentialImpl>(1).parameters()[0].zero_();
  auto zeroed = encoder->backbone_2d->forward(canvas);
  auto bn1 = encoder->backbone_2d->deblocks->at<torch::nn::SequentialImpl>(1).ptr(1)->as<torch::nn::BatchNorm2d>();
  auto constant = torch::relu(bn1->bias - bn1->running_mean * bn1->weight / torch::sqrt(bn1->running_var + 1e-3));
  EXPECT_TRUE(torch::allclose(zeroed.slice(1, 32, 64), constant.view({1, -1, 1, 1}).expand({2, 32, 32, 64})));
  EXPECT_TRUE(torch::equal(zeroed.slice(1, 0, 32), bev.slice(1, 0, 32)));
}

TEST(Encoder, BevShapesOfBothConfigs) {
  auto tiny = load_config(sensvla::testing::source_path("configs/tiny.toml"));
  auto big = load_config(sensvla::testing::source_path("configs/sensvla-2b.toml"));
  auto t = bev_shape(tiny.lidar), b = bev_shape(big.lidar);
  EXPECT_EQ(std::vector<int64_t>({t.channels, t.height, t.width, t.stride}), std::vector<int64_t>({96, 32, 64, 2}));
  EXPECT_EQ(std::vector<int64_t>({b.channels, b.height, b.width, b.stride}), std::vector<int64_t>({384, 128, 176, 2}));
  auto bad = tiny.lidar;
  bad.upsample_strides = {1, 2, 2};
  EXPECT_NE(error_of([&] { bev_shape(bad); }).find("lidar.upsample_strides"), std::string::npos);
}

TEST(Encoder, ForwardOnPillarisedCloud) {
  torch::NoGradGuard no_grad;
  auto config = small_lidar_config();
  Pillariser pillariser(config);
  PointPillarsEncoder encoder(config);
  encoder->eval();
  auto points = random_cloud(config, 3000, 9);
  auto batch = torch::randint(0, 2, {3000}, torch::kInt64);
  auto bev = encoder->forward(pillariser.run_cpu(points, batch, 2));
  EXPECT_EQ(bev.sizes(), (std::vector<int64_t>{2, 24, 16, 32}));
  // Sample 1 alone gives the same map: samples do not mix.
  auto mask = batch == 1;
  auto alone = encoder->forward(pillariser.run_cpu(points.index({mask}).contiguous()));
  EXPECT_TRUE(torch::allclose(bev[1], alone[0], 1e-5, 1e-5));
}

TEST(Encoder, SaveLoadRoundTripIsExact) {
  TempDir dir;
  Config config;
  config.lidar = small_lidar_config();
  PointPillarsEncoder encoder(config.lidar);
  randomise_norms(*encoder);
  save_encoder(*encoder, config, dir.path());
  auto loaded = load_encoder(dir.path());
  EXPECT_TRUE(loaded.encoder->frozen());
  EXPECT_EQ(loaded.weights_hash, encoder_weights_hash(*encoder));
  EXPECT_EQ(loaded.report.tensors, static_cast<int64_t>(encoder_weight_table(config.lidar).size()));
  EXPECT_TRUE(loaded.report.unused.empty());
  torch::NoGradGuard no_grad;
  encoder->eval();
  auto pillars = Pillariser(config.lidar).run_cpu(random_cloud(config.lidar, 2000, 3));
  EXPECT_TRUE(torch::equal(loaded.encoder->forward(pillars), encoder->forward(pillars)));
  // A changed weight changes the hash.
  encoder->vfe->pfn_layers->at<PfnLayerImpl>(0).linear->weight[0][0].add_(1e-3);
  EXPECT_NE(loaded.weights_hash, encoder_weights_hash(*encoder));
}

TEST(Encoder, LoadIsStrict) {
  TempDir dir;
  auto config = small_lidar_config();
  PointPillarsEncoder encoder(config);
  std::vector<NamedTensor> tensors;
  for (const auto& item : encoder->named_parameters(true)) tensors.push_back({item.key(), item.value().detach()});
  for (const auto& item : encoder->named_buffers(true)) tensors.push_back({item.key(), item.value()});
  auto write = [&](std::vector<NamedTensor> list) {
    save_safetensors(dir.file("e.safetensors"), list);
    return dir.file("e.safetensors");
  };
  auto with_extra = tensors;
  with_extra.push_back({"dense_head.conv_cls.weight", torch::zeros({2, 2})});
  EXPECT_EQ(load_encoder_weights(*encoder, write(with_extra)).unused,
            std::vector<std::string>{"dense_head.conv_cls.weight"});
  auto missing = tensors;
  missing.erase(missing.begin() + 3);
  std::string name = tensors[3].name;
  EXPECT_NE(error_of([&] { load_encoder_weights(*encoder, write(missing)); }).find("'" + name + "': missing"),
            std::string::npos);
  auto wrong = tensors;
  wrong[0].tensor = torch::zeros({3, 3});
  std::string message = error_of([&] { load_encoder_weights(*encoder, write(wrong)); });
  EXPECT_NE(message.find("expected shape [8, 11], found [3, 3]"), std::string::npos) << message;
}

// The policy owns a frozen encoder and trainable BEV tokens; one optimiser
// step over the policy must leave every encoder tensor bit-identical.
struct TinyPolicyImpl : torch::nn::Module {
  explicit TinyPolicyImpl(const Config& c) {
    encoder = register_module("encoder", PointPillarsEncoder(c.lidar));
    tokens = register_module("tokens", BevTokenizer(c));
  }
  PointPillarsEncoder encoder{nullptr};
  BevTokenizer tokens{nullptr};
};
TORCH_MODULE(TinyPolicy);

TEST(Encoder, FrozenEncoderIsBitIdenticalAfterATrainingStep) {
  Config config;
  config.lidar = small_lidar_config();
  config.expert.width = 32;
  config.expert.heads = 4;
  config.bev.tokens = 4;
  TinyPolicy policy(config);
  randomise_norms(*policy->encoder);
  policy->encoder->freeze();
  policy->train();  // must not reach the encoder's BatchNorm
  EXPECT_FALSE(policy->encoder->is_training());
  std::vector<torch::Tensor> before;
  for (const auto& t : policy->encoder->parameters()) before.push_back(t.clone());
  for (const auto& t : policy->encoder->buffers()) before.push_back(t.clone());
  auto tokens_before = policy->tokens->latents.clone();

  torch::optim::AdamW optimizer(policy->parameters(), torch::optim::AdamWOptions(1e-2));
  auto pillars = Pillariser(config.lidar).run_cpu(random_cloud(config.lidar, 2000, 8));
  auto out = policy->tokens->forward(policy->encoder->forward(pillars));
  out.pow(2).mean().backward();
  optimizer.step();

  size_t i = 0;
  for (const auto& t : policy->encoder->parameters()) EXPECT_TRUE(torch::equal(t, before[i++]));
  for (const auto& t : policy->encoder->buffers()) EXPECT_TRUE(torch::equal(t, before[i++]));
  EXPECT_FALSE(torch::equal(policy->tokens->latents, tokens_before));
}

}  // namespace
}  // namespace sensvla::lidar

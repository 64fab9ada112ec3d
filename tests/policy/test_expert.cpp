// Action expert and its parts: attention against a naive per-head loop
// (masks, all-masked rows), causal masks layer by layer, the gated BEV
// layer as the identity at init, cached keys/values against recomputation,
// the history encoder's masking, and a tiny expert overfitting one batch.
#include <gtest/gtest.h>

#include <cmath>

#include "core/config.h"
#include "policy/expert.h"
#include "policy/flow.h"
#include "policy/history.h"

namespace sensvla::policy {
namespace {

ExpertConfig tiny_expert(double dropout = 0.0) {
  ExpertConfig c;
  c.width = 32;
  c.heads = 4;
  c.dropout = dropout;
  c.layers = 5;
  c.cross_sources = {"vlm", "bev", "both", "both"};
  c.time_embed_dim = 16;
  return c;
}

std::vector<CrossSource> sources_of(const ExpertConfig& c) {
  std::vector<CrossSource> s;
  for (const auto& n : c.cross_sources) s.push_back(parse_cross_source(n));
  return s;
}

ExpertContext random_context(int64_t b, int64_t width, uint64_t seed) {
  torch::manual_seed(seed);
  ExpertContext c;
  c.context = torch::randn({b, 7, width});
  c.context_mask = torch::ones({b, 7}, torch::kBool);
  c.context_mask[0][6] = false;
  c.bev = torch::randn({b, 5, width});
  return c;
}

// Naive attention: every (batch, head, query) row as its own softmax.
torch::Tensor naive_attention(AttentionImpl& a, const torch::Tensor& x, const torch::Tensor& src,
                              const torch::Tensor& mask) {
  auto q = a.q(x), k = a.k(src), v = a.v(src);
  auto out = torch::zeros_like(q);
  const int64_t dh = a.head_dim;
  for (int64_t b = 0; b < x.size(0); ++b)
    for (int64_t h = 0; h < a.heads; ++h)
      for (int64_t i = 0; i < x.size(1); ++i) {
        auto qi = q[b][i].narrow(0, h * dh, dh);
        std::vector<double> s;
        double mx = -1e300;
        bool any = false;
        for (int64_t j = 0; j < src.size(1); ++j) {
          bool ok = !mask.defined() || mask[b][j].item<bool>();
          double sc = ok ? (qi * k[b][j].narrow(0, h * dh, dh)).sum().item<double>() / std::sqrt(double(dh)) : -1e300;
          s.push_back(sc);
          if (ok) any = true, mx = std::max(mx, sc);
        }
        if (!any) continue;  // attends nothing: zero before the output projection
        double z = 0;
        for (auto& e : s) z += (e = e <= -1e299 ? 0.0 : std::exp(e - mx));
        for (int64_t j = 0; j < src.size(1); ++j)
          out[b][i].narrow(0, h * dh, dh) += (s[j] / z) * v[b][j].narrow(0, h * dh, dh);
      }
  auto y = a.o(out);
  if (mask.defined()) y = y * mask.any(1).to(y.scalar_type()).view({-1, 1, 1});
  return y;
}

TEST(PolicyAttention, MatchesNaiveLoopWithMaskAndAllMaskedRow) {
  torch::manual_seed(1);
  Attention a(16, 4);
  auto x = torch::randn({3, 4, 16}), src = torch::randn({3, 6, 16});
  auto mask = torch::ones({3, 6}, torch::kBool);
  mask[0].narrow(0, 2, 3).fill_(false);
  mask[2].fill_(false);  // a sample with no valid key
  torch::NoGradGuard ng;
  auto fast = a->attend(x, a->project(src, mask), false);
  auto ref = naive_attention(*a, x, src, mask);
  EXPECT_TRUE(torch::allclose(fast, ref, 1e-5, 1e-5)) << (fast - ref).abs().max();
  EXPECT_EQ(fast[2].abs().max().item<float>(), 0.0f);
}

TEST(PolicyAttention, AllMaskedRowHasFiniteGradients) {
  torch::manual_seed(2);
  Attention a(16, 4);
  auto x = torch::randn({2, 3, 16}, torch::requires_grad());
  auto mask = torch::zeros({2, 5}, torch::kBool);
  a->attend(x, a->project(torch::randn({2, 5, 16}), mask), false).sum().backward();
  EXPECT_TRUE(torch::isfinite(x.grad()).all().item<bool>());
  for (auto& p : a->parameters()) EXPECT_TRUE(torch::isfinite(p.grad()).all().item<bool>());
}

// Output at chunk step k of a causal layer must not move when steps > k change.
TEST(PolicyExpert, CausalLayersIgnoreLaterStepsLayerByLayer) {
  auto c = tiny_expert();
  ActionExpert e(c, sources_of(c), 10);
  e->eval();
  auto ctx = random_context(2, c.width, 3);
  auto cache = e->prepare(ctx);
  torch::NoGradGuard ng;
  for (size_t l = 0; l < e->layers->size(); ++l) {
    auto* layer = e->layers->ptr(l)->as<ExpertLayerImpl>();
    const KeyValue* kv = l == 0 ? nullptr : &cache.layers[l - 1];
    auto x = torch::randn({2, 10, c.width});
    auto y = layer->forward(x, kv);
    for (int64_t k = 0; k < 9; ++k) {
      auto x2 = x.clone();
      x2.narrow(1, k + 1, 10 - k - 1).copy_(torch::randn({2, 10 - k - 1, c.width}));
      auto y2 = layer->forward(x2, kv);
      bool past_same = torch::allclose(y2.narrow(1, 0, k + 1), y.narrow(1, 0, k + 1), 0, 1e-6);
      if (l == 0) {
        EXPECT_FALSE(past_same) << "layer 0 must be bidirectional (k=" << k << ")";
      } else {
        EXPECT_TRUE(past_same) << "layer " << l << " leaks steps > " << k;
      }
      EXPECT_FALSE(torch::allclose(y2.narrow(1, k + 1, 1), y.narrow(1, k + 1, 1))) << "layer " << l;
    }
  }
}

TEST(PolicyExpert, GatedBevLayerIsIdentityOfBevAtInit) {
  auto c = tiny_expert();
  ActionExpert e(c, sources_of(c), 10);
  auto* layer = e->layers->ptr(2)->as<ExpertLayerImpl>();
  ASSERT_EQ(layer->source, CrossSource::Bev);
  ASSERT_TRUE(layer->gate.defined());
  EXPECT_EQ(layer->gate.item<float>(), 0.0f);
  auto x = torch::randn({2, 10, c.width});
  auto ctx_a = random_context(2, c.width, 4), ctx_b = random_context(2, c.width, 5);
  auto kv_a = layer->project(ctx_a), kv_b = layer->project(ctx_b);
  // The same layer with its cross-attention removed: self-attention and FF only.
  auto h = x + layer->self_attn(layer->norm_self(x), true);
  auto no_cross = h + layer->ff(layer->norm_ff(h));
  auto ya = layer->forward(x, &kv_a);
  EXPECT_TRUE(torch::equal(ya, layer->forward(x, &kv_b)));
  EXPECT_TRUE(torch::allclose(ya, no_cross, 0, 1e-6));
  // ... and the gate can learn: its gradient is not zero, and opening it lets BEV in.
  ya.pow(2).sum().backward();
  EXPECT_GT(layer->gate.grad().abs().item<float>(), 0.0f);
  torch::NoGradGuard ng;
  layer->gate.fill_(0.5);
  EXPECT_FALSE(torch::allclose(layer->forward(x, &kv_a), layer->forward(x, &kv_b)));
}

TEST(PolicyExpert, BaselineSourcesHaveNoGate) {
  auto c = tiny_expert();
  ActionExpert e(c, std::vector<CrossSource>(4, CrossSource::Vlm), 10);
  EXPECT_FALSE(e->reads_bev());
  for (const auto& p : e->named_parameters()) EXPECT_EQ(p.key().find("gate"), std::string::npos) << p.key();
  ExpertContext ctx = random_context(2, c.width, 6);
  ctx.bev = torch::Tensor();
  torch::NoGradGuard ng;
  auto v = e->forward(torch::randn({2, 10, 6}), torch::rand({2}), e->prepare(ctx));
  EXPECT_TRUE(torch::isfinite(v).all().item<bool>());
}

TEST(PolicyExpert, CachedKeysValuesEqualRecomputation) {
  auto c = tiny_expert();
  ActionExpert e(c, sources_of(c), 10);
  e->eval();
  auto ctx = random_context(3, c.width, 7);
  ctx.bev_mask = torch::ones({3, 5}, torch::kBool);
  ctx.bev_mask[1].fill_(false);  // one sample as the no-bev ablation
  torch::NoGradGuard ng;
  auto noise = torch::randn({3, 10, 6});
  int64_t cached_calls = 0, uncached_calls = 0;
  auto cache = e->prepare(ctx);
  auto cached =
      integrate([&](const torch::Tensor& x, const torch::Tensor& t) { return ++cached_calls, e->forward(x, t, cache); },
                noise, Solver::Midpoint, 10);
  auto recomputed = integrate(
      [&](const torch::Tensor& x, const torch::Tensor& t) { return ++uncached_calls, e->forward_uncached(x, t, ctx); },
      noise, Solver::Midpoint, 10);
  EXPECT_EQ(cached_calls, 20);
  EXPECT_EQ(uncached_calls, 20);
  EXPECT_TRUE(torch::allclose(cached, recomputed, 0, 1e-6)) << (cached - recomputed).abs().max();
  // The cache really depends on the observation: another context gives another chunk.
  auto other = e->prepare(random_context(3, c.width, 8));
  auto v1 = e->forward(noise, torch::full({3}, 0.5), cache), v2 = e->forward(noise, torch::full({3}, 0.5), other);
  EXPECT_FALSE(torch::allclose(v1, v2));
}

TEST(PolicyExpert, RejectsMissingBevAndBadShapes) {
  auto c = tiny_expert();
  ActionExpert e(c, sources_of(c), 10);
  auto ctx = random_context(2, c.width, 9);
  ctx.bev = torch::Tensor();
  EXPECT_THROW(e->prepare(ctx), c10::Error);
  auto good = e->prepare(random_context(2, c.width, 9));
  EXPECT_THROW(e->forward(torch::randn({2, 9, 6}), torch::rand({2}), good), c10::Error);
  EXPECT_THROW(e->forward(torch::randn({2, 10, 6}), torch::rand({3}), good), c10::Error);
}

TEST(PolicyExpert, TinyExpertOverfitsOneBatch) {
  auto c = tiny_expert();
  torch::manual_seed(10);
  ActionExpert e(c, sources_of(c), 10);
  auto ctx = random_context(4, c.width, 11);
  auto actions = torch::randn({4, 10, 6});
  auto targets = flow_targets(actions, torch::randn({4, 10, 6}), sample_beta(4, 2, 5));
  torch::optim::Adam opt(e->parameters(), torch::optim::AdamOptions(3e-3));
  const std::vector<double> w(6, 1.0);
  double first = 0, last = 1e30;
  for (int step = 0; step < 300; ++step) {
    opt.zero_grad();
    auto loss = flow_loss(e->forward(targets.x_t, targets.t, e->prepare(ctx)), targets.u, w);
    loss.backward();
    opt.step();
    // Adam can spike on any single step; judge the best of the last 20.
    if (step == 0) first = loss.item<double>();
    if (step >= 280) last = std::min(last, loss.item<double>());
  }
  // Fixed noise and times: a perfect fit exists, so the loss must collapse.
  EXPECT_GT(first, 1.0);
  EXPECT_LT(last, 1e-2 * first) << "first " << first << " last " << last;
}

TEST(PolicyHistory, ShapesForMeanPoolAndResampler) {
  HistoryConfig h;
  h.channels = {8, 16, 32};
  for (int tokens : {1, 4}) {
    h.tokens = tokens;
    StateHistoryEncoder enc(h, 10, 24, 4);
    auto y = enc(torch::randn({3, 10, 20}));
    EXPECT_EQ(y.sizes(), torch::IntArrayRef({3, tokens, 24}));
    EXPECT_EQ(enc->step_embed.defined(), tokens > 1);
  }
  StateHistoryEncoder enc(h, 10, 24, 4);
  EXPECT_THROW(enc(torch::randn({3, 9, 20})), c10::Error);
  EXPECT_THROW(enc(torch::randn({3, 10, 19})), c10::Error);
}

TEST(PolicyHistory, DroppedStepsDoNotReachTheTokens) {
  HistoryConfig h;
  h.channels = {8, 16, 32};
  for (int tokens : {1, 4}) {
    h.tokens = tokens;
    StateHistoryEncoder enc(h, 10, 24, 4);
    auto x = torch::randn({2, 10, 20});
    auto keep = torch::ones({2, 10}, torch::kBool);
    keep[0][3] = false;
    keep[1].narrow(0, 6, 4).fill_(false);
    auto x2 = x.clone();
    x2[0][3] += 5.0;
    x2[1].narrow(0, 6, 4) -= 3.0;
    torch::NoGradGuard ng;
    EXPECT_TRUE(torch::allclose(enc(x, keep), enc(x2, keep), 0, 1e-6)) << "tokens " << tokens;
    EXPECT_FALSE(torch::allclose(enc(x), enc(x2)));
  }
}

}  // namespace
}  // namespace sensvla::policy

namespace sensvla::policy {
namespace {

// The history convolutions against a float64 loop reference, forward and
// gradients, repeated: the oneDNN Conv1d backward this replaces gave weight
// gradients of 1e9..1e29 that changed from run to run on these shapes.
TEST(PolicyHistory, ConvolutionAndGradientsMatchAReference) {
  torch::manual_seed(3);
  torch::nn::Conv1d conv(torch::nn::Conv1dOptions(20, 16, 3).padding(1));
  const int64_t b = 8, c = 20, l = 10, out = 16;
  auto x = torch::randn({b, c, l});
  auto g = torch::randn({b, out, l});  // upstream gradient
  // Reference: y[n, o, t] = bias[o] + sum_{i, j} w[o, i, j] * x[n, i, t + j - 1] (zero outside).
  auto xd = x.to(torch::kFloat64), wd = conv->weight.detach().to(torch::kFloat64), gd = g.to(torch::kFloat64);
  auto y_ref = torch::zeros({b, out, l}, torch::kFloat64), gw_ref = torch::zeros({out, c, 3}, torch::kFloat64);
  auto xa = xd.accessor<double, 3>(), wa = wd.accessor<double, 3>(), ga = gd.accessor<double, 3>();
  auto ya = y_ref.accessor<double, 3>(), gwa = gw_ref.accessor<double, 3>();
  for (int64_t n = 0; n < b; ++n)
    for (int64_t o = 0; o < out; ++o)
      for (int64_t t = 0; t < l; ++t) {
        double acc = conv->bias[o].item<double>();
        for (int64_t i = 0; i < c; ++i)
          for (int64_t j = 0; j < 3; ++j) {
            const int64_t s = t + j - 1;
            if (s < 0 || s >= l) continue;
            acc += wa[o][i][j] * xa[n][i][s];
            gwa[o][i][j] += ga[n][o][t] * xa[n][i][s];
          }
        ya[n][o][t] = acc;
      }
  for (int repeat = 0; repeat < 3; ++repeat) {
    conv->zero_grad();
    auto y = conv1d_same(x, *conv);
    ASSERT_EQ(y.sizes(), (std::vector<int64_t>{b, out, l}));
    EXPECT_TRUE(torch::allclose(y.to(torch::kFloat64), y_ref, 1e-5, 1e-5));
    (y * g).sum().backward();
    EXPECT_TRUE(torch::allclose(conv->weight.grad().to(torch::kFloat64), gw_ref, 1e-4, 1e-4))
        << (conv->weight.grad().to(torch::kFloat64) - gw_ref).abs().max().item<double>();
    EXPECT_TRUE(torch::allclose(conv->bias.grad().to(torch::kFloat64), gd.sum(at::IntArrayRef({0, 2})), 1e-4, 1e-4));
  }
}

}  // namespace
}  // namespace sensvla::policy

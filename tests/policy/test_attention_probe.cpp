// The expert's diagnostics probe (expert.h, BevAttentionProbe): the
// outputs are bit for bit those without it (cached and uncached forward),
// the BEV attention share of every layer lies in [0, 1] (0 for vlm, 1 for
// bev layers) and equals a naive recomputation, one softmax per (sample,
// head, query) row in double, on a tiny expert with masked keys and a
// sample whose BEV is masked entirely; gate_values are tanh of the gates.
#include <gtest/gtest.h>

#include <cmath>

#include "core/config.h"
#include "policy/expert.h"

namespace sensvla::policy {
namespace {

ExpertConfig tiny_expert() {
  ExpertConfig c;
  c.width = 32;
  c.heads = 4;
  c.dropout = 0.0;
  c.layers = 5;
  c.cross_sources = {"vlm", "bev", "both", "both"};
  c.time_embed_dim = 16;
  return c;
}

ActionExpert make_expert(const ExpertConfig& c) {
  std::vector<CrossSource> s;
  for (const auto& n : c.cross_sources) s.push_back(parse_cross_source(n));
  torch::manual_seed(3);
  ActionExpert e(c, s, 10);
  e->eval();
  return e;
}

// Three samples: sample 0 misses a context token, sample 2 has no valid BEV token.
ExpertContext masked_context(int64_t width) {
  torch::manual_seed(11);
  ExpertContext c;
  c.context = torch::randn({3, 7, width});
  c.context_mask = torch::ones({3, 7}, torch::kBool);
  c.context_mask[0][6] = false;
  c.bev = torch::randn({3, 5, width}) * 2.0;
  c.bev_mask = torch::ones({3, 5}, torch::kBool);
  c.bev_mask[1][0] = false;
  c.bev_mask[2].fill_(false);
  return c;
}

// Sum over rows of the mass on keys >= bev_from, and the rows with a valid key, from per-row softmaxes in double.
std::pair<double, int64_t> naive_mass(AttentionImpl& a, const torch::Tensor& query, const KeyValue& kv, int64_t bev_from) {
  auto q = a.q(query);  // [B, A, W]
  const int64_t dh = a.head_dim, tk = kv.k.size(2);
  double mass = 0;
  int64_t rows = 0;
  for (int64_t b = 0; b < query.size(0); ++b)
    for (int64_t h = 0; h < a.heads; ++h)
      for (int64_t i = 0; i < query.size(1); ++i) {
        std::vector<double> s(tk, 0.0);
        std::vector<bool> ok(tk, true);
        double mx = -1e300;
        for (int64_t j = 0; j < tk; ++j) {
          ok[j] = !kv.mask.defined() || kv.mask[b][j].item<bool>();
          if (!ok[j]) continue;
          s[j] = (q[b][i].narrow(0, h * dh, dh) * kv.k[b][h][j]).sum().item<double>() / std::sqrt(double(dh));
          mx = std::max(mx, s[j]);
        }
        double total = 0, bev = 0;
        for (int64_t j = 0; j < tk; ++j) {
          if (!ok[j]) continue;
          total += std::exp(s[j] - mx);
          if (bev_from >= 0 && j >= bev_from) bev += std::exp(s[j] - mx);
        }
        if (total == 0) continue;  // no valid key: the row is not counted
        ++rows;
        mass += bev / total;
      }
  return {mass, rows};
}

TEST(AttentionProbe, OutputsAreBitIdenticalWithTheProbe) {
  const auto c = tiny_expert();
  auto e = make_expert(c);
  for (auto* g : {&e->layers->ptr(2)->as<ExpertLayerImpl>()->gate}) {
    torch::NoGradGuard ng;
    g->fill_(0.4);  // the gated layer contributes
  }
  const auto ctx = masked_context(c.width);
  torch::manual_seed(5);
  const auto x = torch::randn({3, 10, kActionDim});
  const auto t = torch::tensor({0.1f, 0.5f, 0.9f});
  torch::NoGradGuard ng;
  const auto cache = e->prepare(ctx);
  const auto plain = e->forward(x, t, cache), plain_uncached = e->forward_uncached(x, t, ctx);
  BevAttentionProbe probe;
  e->probe = &probe;
  const auto probed = e->forward(x, t, cache), probed_uncached = e->forward_uncached(x, t, ctx);
  e->probe = nullptr;
  EXPECT_TRUE(torch::equal(plain, probed));
  EXPECT_TRUE(torch::equal(plain_uncached, probed_uncached));
  EXPECT_EQ(probe.share().size(), 4u);
  // Two forwards measured: every layer counted twice.
  EXPECT_EQ(probe.rows[0] % 2, 0);
}

TEST(AttentionProbe, ShareEqualsNaiveRecomputation) {
  const auto c = tiny_expert();
  auto e = make_expert(c);
  const auto ctx = masked_context(c.width);
  torch::manual_seed(6);
  const auto x_t = torch::randn({3, 10, kActionDim});
  const auto t = torch::tensor({0.2f, 0.6f, 1.0f});
  torch::NoGradGuard ng;
  const auto cache = e->prepare(ctx);
  BevAttentionProbe probe;
  e->probe = &probe;
  e->forward(x_t, t, cache);
  e->probe = nullptr;

  // Walk the layers by hand: the query input of layer i's cross-attention is LN(x + SelfAttn(LN x)).
  auto x = e->embed(x_t, t);
  const auto share = probe.share();
  ASSERT_EQ(share.size(), 4u);
  for (size_t i = 0; i < e->layers->size(); ++i) {
    auto* layer = e->layers->ptr(i)->as<ExpertLayerImpl>();
    if (i > 0) {
      auto after_self = x + layer->self_attn(layer->norm_self(x), true);
      const auto [mass, rows] =
          naive_mass(*layer->cross_attn, layer->norm_cross(after_self), cache.layers[i - 1], cache.bev_from[i - 1]);
      EXPECT_EQ(probe.rows[i - 1], rows) << "layer " << i;
      EXPECT_NEAR(share[i - 1], mass / double(rows), 1e-5) << "layer " << i;
      EXPECT_GE(share[i - 1], 0.0);
      EXPECT_LE(share[i - 1], 1.0);
    }
    x = layer->forward(x, i == 0 ? nullptr : &cache.layers[i - 1]);
  }
  EXPECT_EQ(share[0], 0.0);                  // vlm: no BEV key
  EXPECT_NEAR(share[1], 1.0, 1e-6);          // bev: only BEV keys
  EXPECT_EQ(probe.rows[1], 2 * 4 * 10);      // sample 2 (all BEV masked) is not counted
  EXPECT_EQ(probe.rows[2], 3 * 4 * 10);      // both: every sample has a context key
  EXPECT_GT(share[2], 0.0);
  EXPECT_LT(share[2], 1.0);
}

TEST(AttentionProbe, GateValuesAreTanhOfTheGates) {
  auto e = make_expert(tiny_expert());
  {
    torch::NoGradGuard ng;
    e->layers->ptr(2)->as<ExpertLayerImpl>()->gate.fill_(-0.7);
  }
  const auto gates = e->gate_values();
  ASSERT_EQ(gates.size(), 1u);
  EXPECT_EQ(gates[0].first, 2);
  EXPECT_DOUBLE_EQ(gates[0].second, std::tanh(double(-0.7f)));
}

}  // namespace
}  // namespace sensvla::policy

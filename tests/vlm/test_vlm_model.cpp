// The backbone end to end on tiny random checkpoints: layout of the output,
// truncation (equal to the first blocks of the full model, dropped shards
// never opened), the padded batch against single runs, strict loading, LoRA
// (zero-init no-op, only adapters and the state MLP train, merge/unmerge,
// adapter files) and bf16/sharded loading.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "core/config.h"
#include "core/error.h"
#include "core/safetensors.h"
#include "vlm/lora.h"
#include "vlm_test_util.h"

namespace sensvla::vlm {
namespace {

using sensvla::testing::error_of;
using sensvla::testing::TempDir;
using testing::sample_input;
using testing::write_tiny;


Qwen3VLOptions tiny_options(int64_t n_layers = 0) {
  Qwen3VLOptions o;
  o.n_layers = n_layers;
  o.state_mlp_hidden = 16;
  return o;
}

// Rewrites DIR/model.safetensors through `edit` (name -> tensor map).
void edit_checkpoint(const std::string& dir, const std::function<void(std::map<std::string, torch::Tensor>&)>& edit) {
  std::map<std::string, torch::Tensor> tensors;
  {
    auto ckpt = Checkpoint::open(dir);
    for (const auto& n : ckpt.names()) tensors[n] = ckpt.tensor(n).clone();
  }
  edit(tensors);
  std::vector<NamedTensor> out;
  for (auto& [n, t] : tensors) out.push_back({n, t});
  save_safetensors(dir + "/model.safetensors", out);
}

TEST(VlmModel, ForwardLayoutForTwoViewsPromptAndState) {
  TempDir tmp;
  auto loaded = load_qwen3vl(write_tiny(tmp.path()), tiny_options());
  auto& m = loaded.model;
  EXPECT_TRUE(loaded.report.unused.empty());
  EXPECT_EQ(loaded.report.absent_optional, (std::vector<std::string>{"lm_head.weight"}));  // tied
  auto in = sample_input(m->config, {{64, 64}, {64, 96}}, 5, 1);
  torch::NoGradGuard no_grad;
  auto out = m->forward(in);
  // <|im_start|>user\n, (vs, 4 pads, ve), (vs, 6 pads, ve), 5 text, 5 closing, state.
  int64_t t = 3 + 6 + 8 + 5 + 5 + 1;
  ASSERT_EQ(out.hidden.sizes(), torch::IntArrayRef({1, t, 64}));
  EXPECT_TRUE(torch::isfinite(out.hidden).all().item<bool>());
  const auto& l = out.layout[0];
  EXPECT_EQ(l.images, (std::vector<Range>{{4, 8}, {10, 16}}));
  EXPECT_EQ(l.text, (std::vector<Range>{{0, 4}, {8, 10}, {16, 27}}));
  EXPECT_EQ(l.state, t - 1);
  EXPECT_EQ(out.image_mask.sum().item<int64_t>(), 10);
  EXPECT_TRUE(out.mask.all().item<bool>());
  // The state token sits one position after the prompt, on all three axes.
  auto last = out.position_ids.select(2, t - 1).select(1, 0);
  EXPECT_EQ(last[0].item<int64_t>(), out.position_ids[0][0][t - 2].item<int64_t>() + 1);
  EXPECT_TRUE(last.eq(last[0]).all().item<bool>());
  // The state changes the state token's output (and only tokens at or after it: causal).
  auto in2 = in;
  in2.state = in.state + 1.0;
  auto out2 = m->forward(in2);
  EXPECT_TRUE(torch::allclose(out.hidden.slice(1, 0, t - 1), out2.hidden.slice(1, 0, t - 1), 1e-6, 1e-6));
  EXPECT_FALSE(torch::allclose(out.hidden.slice(1, t - 1), out2.hidden.slice(1, t - 1), 1e-3, 1e-3));
}

TEST(VlmModel, TruncatedEqualsFirstLayersOfFullModel) {
  TempDir tmp;
  write_tiny(tmp.path());
  auto full = load_qwen3vl(tmp.path(), tiny_options()).model;
  auto cut = load_qwen3vl(tmp.path(), tiny_options(3));
  EXPECT_EQ(cut.model->n_layers(), 3);
  EXPECT_EQ(cut.report.dropped, 11);  // one block: 11 tensors
  EXPECT_TRUE(cut.report.unused.empty());
  auto in = sample_input(full->config, {{64, 64}, {96, 64}}, 6, 2);
  torch::NoGradGuard no_grad;
  ForwardTrace trace;
  auto reference = full->forward(in, &trace);
  // Embeddings, blocks 0-2 (each before its DeepStack addition), the final norm.
  ASSERT_EQ(trace.hidden_states.size(), 5u);
  EXPECT_TRUE(torch::equal(trace.hidden_states[4], reference.hidden));
  auto h = trace.hidden_states[3].clone();  // block 2's output, plus its DeepStack feature:
  auto rows = reference.image_mask.reshape({-1}).nonzero().squeeze(1);
  h.view({-1, h.size(2)}).index_add_(0, rows, trace.deepstack[2]);
  auto expected = full->language_model->norm(h);
  auto got = cut.model->forward(in).hidden;
  EXPECT_TRUE(torch::allclose(got, expected, 1e-5, 1e-5));
  EXPECT_FALSE(torch::allclose(got, reference.hidden, 1e-3, 1e-3));  // block 3 does change things
  // DeepStack needs three blocks.
  EXPECT_NE(error_of([&] { load_qwen3vl(tmp.path(), tiny_options(2)); }).find("vlm.n_layers"), std::string::npos);
}

TEST(VlmModel, TruncationNeverOpensDroppedShard) {
  TempDir tmp;
  RandomCheckpointOptions o;
  o.split_layers_from = 3;
  write_tiny(tmp.path(), o);
  std::filesystem::remove(tmp.file("model-00002-of-00002.safetensors"));  // only block 3 lived there
  auto cut = load_qwen3vl(tmp.path(), tiny_options(3));
  EXPECT_EQ(cut.report.dropped, 11);
  torch::NoGradGuard no_grad;
  auto out = cut.model->forward(sample_input(cut.model->config, {{64, 64}}, 3, 4));
  EXPECT_TRUE(torch::isfinite(out.hidden).all().item<bool>());
  EXPECT_THROW(load_qwen3vl(tmp.path(), tiny_options()), Error);  // the full model does need it
}

TEST(VlmModel, PaddedBatchMatchesSingleRuns) {
  TempDir tmp;
  auto m = load_qwen3vl(write_tiny(tmp.path()), tiny_options()).model;
  auto a = sample_input(m->config, {{64, 64}, {64, 96}}, 7, 5);
  auto b = sample_input(m->config, {{96, 64}}, 2, 6);
  auto c = sample_input(m->config, {}, 4, 7);  // no views: cameras absent
  BackboneInput batch;
  batch.ids = {a.ids[0], b.ids[0], c.ids[0]};
  batch.pixel_values = torch::cat({a.pixel_values, b.pixel_values}, 0);
  batch.grids = {a.grids[0], a.grids[1], b.grids[0]};
  batch.state = torch::cat({a.state, b.state, c.state}, 0);
  torch::NoGradGuard no_grad;
  auto out = m->forward(batch);
  int64_t i = 0;
  for (const auto* single : {&a, &b, &c}) {
    auto one = m->forward(*single);
    int64_t len = one.hidden.size(1);
    EXPECT_EQ(out.layout[i].length, len);
    EXPECT_TRUE(out.mask[i].slice(0, 0, len).all().item<bool>());
    EXPECT_FALSE(out.mask[i].slice(0, len).any().item<bool>());
    EXPECT_TRUE(torch::allclose(out.hidden[i].slice(0, 0, len), one.hidden[0], 1e-4, 1e-5)) << "sample " << i;
    ++i;
  }
  EXPECT_NE(error_of([&] {
              auto bad = batch;
              bad.grids.pop_back();
              m->forward(bad);
            }).find("sample 1"),
            std::string::npos);
}

TEST(VlmLoading, MissingKeyIsAnError) {
  TempDir tmp;
  write_tiny(tmp.path());
  edit_checkpoint(tmp.path(), [](auto& t) { t.erase("model.language_model.layers.1.self_attn.k_norm.weight"); });
  auto msg = error_of([&] { load_qwen3vl(tmp.path(), tiny_options()); });
  EXPECT_NE(msg.find("'model.language_model.layers.1.self_attn.k_norm.weight' is missing (expected shape [32])"),
            std::string::npos)
      << msg;
  // A tensor of a dropped block may be missing: it is never looked for.
  TempDir other;
  write_tiny(other.path());
  edit_checkpoint(other.path(), [](auto& t) { t.erase("model.language_model.layers.3.mlp.up_proj.weight"); });
  EXPECT_EQ(load_qwen3vl(other.path(), tiny_options(3)).report.dropped, 10);
  EXPECT_NE(error_of([&] { load_qwen3vl(other.path(), tiny_options()); }).find("layers.3.mlp.up_proj.weight"),
            std::string::npos);
}

TEST(VlmLoading, WrongShapeIsAnError) {
  TempDir tmp;
  write_tiny(tmp.path());
  edit_checkpoint(tmp.path(), [](auto& t) { t["model.visual.blocks.2.attn.qkv.weight"] = torch::zeros({96, 31}); });
  auto msg = error_of([&] { load_qwen3vl(tmp.path(), tiny_options()); });
  EXPECT_NE(msg.find("'model.visual.blocks.2.attn.qkv.weight': expected shape [96, 32], found [96, 31]"),
            std::string::npos)
      << msg;
}

TEST(VlmLoading, WrongDtypeIsAnError) {
  TempDir tmp;
  write_tiny(tmp.path());
  edit_checkpoint(tmp.path(),
                  [](auto& t) { t["model.language_model.norm.weight"] = torch::ones({64}, torch::kInt32); });
  auto msg = error_of([&] { load_qwen3vl(tmp.path(), tiny_options()); });
  EXPECT_NE(msg.find("'model.language_model.norm.weight': expected dtype BF16, F16 or F32, found I32"),
            std::string::npos)
      << msg;
}

TEST(VlmLoading, UnusedKeysAreListedAndUntiedHeadIsChecked) {
  TempDir tmp;
  write_tiny(tmp.path());
  edit_checkpoint(tmp.path(), [](auto& t) {
    t["model.visual.extra.weight"] = torch::zeros({2});
    t["lm_head.weight"] = torch::zeros({151936, 64});
  });
  auto loaded = load_qwen3vl(tmp.path(), tiny_options());
  EXPECT_EQ(loaded.report.unused, (std::vector<std::string>{"model.visual.extra.weight"}));
  EXPECT_TRUE(loaded.report.absent_optional.empty());
  edit_checkpoint(tmp.path(), [](auto& t) { t["lm_head.weight"] = torch::zeros({10, 64}); });
  EXPECT_NE(error_of([&] { load_qwen3vl(tmp.path(), tiny_options()); }).find("'lm_head.weight': expected shape"),
            std::string::npos);
}

TEST(VlmLoading, ShardedAndBf16Agree) {
  TempDir one, sharded, bf16;
  write_tiny(one.path());
  RandomCheckpointOptions o;
  o.shards = 3;
  write_tiny(sharded.path(), o);
  o.shards = 1;
  o.dtype = torch::kBFloat16;
  write_tiny(bf16.path(), o);
  EXPECT_TRUE(std::filesystem::exists(sharded.file("model.safetensors.index.json")));
  EXPECT_EQ(load_qwen3vl_config(bf16.path()).torch_dtype, "bfloat16");
  auto a = load_qwen3vl(one.path(), tiny_options()).model;
  auto b = load_qwen3vl(sharded.path(), tiny_options()).model;
  auto bf16_opts = tiny_options();
  bf16_opts.dtype = torch::kBFloat16;
  auto c = load_qwen3vl(bf16.path(), bf16_opts).model;
  auto in = sample_input(a->config, {{64, 64}}, 4, 8);
  torch::NoGradGuard no_grad;
  auto ha = a->forward(in).hidden, hb = b->forward(in).hidden, hc = c->forward(in).hidden;
  EXPECT_TRUE(ha.equal(hb));
  EXPECT_EQ(hc.scalar_type(), torch::kBFloat16);
  // Same random values rounded to bf16: close, not equal (RMS-normalised output ~ 1).
  double err = (hc.to(torch::kFloat32) - ha).abs().mean().item<double>();
  EXPECT_LT(err, 0.1);
  EXPECT_GT(err, 0.0);
}

TEST(VlmLora, ZeroInitIsNoOpAndOnlyAdaptersAndStateMlpTrain) {
  TempDir tmp;
  auto m = load_qwen3vl(write_tiny(tmp.path()), tiny_options(3)).model;
  auto in = sample_input(m->config, {{64, 64}, {64, 64}}, 5, 9);
  torch::Tensor before;
  {
    torch::NoGradGuard no_grad;
    before = m->forward(in).hidden;
  }
  VlmConfig vc;
  vc.lora_rank = 4;
  vc.lora_alpha = 8;
  vc.lora_layers = 2;
  auto spec = lora_spec_from_config(vc, 3);
  EXPECT_EQ(spec.layers, (std::vector<int64_t>{1, 2}));
  EXPECT_EQ(apply_lora(*m, spec), 14);  // 7 projections in each of 2 blocks
  m->train();                           // LoRA dropout active; B = 0 keeps it a no-op
  auto after = m->forward(in).hidden;
  EXPECT_TRUE(torch::allclose(after, before, 0, 0));

  std::map<std::string, torch::Tensor> snapshot;
  std::vector<torch::Tensor> trainable;
  for (const auto& p : m->named_parameters()) {
    snapshot[p.key()] = p.value().detach().clone();
    if (p.value().requires_grad()) {
      EXPECT_TRUE(Qwen3VLImpl::owned_elsewhere(p.key())) << p.key() << " should be frozen";
      trainable.push_back(p.value());
    }
  }
  EXPECT_EQ(trainable.size(), 14u * 2 + 4);  // A and B of each adapter + state MLP fc1/fc2 weight/bias
  torch::optim::SGD opt(trainable, torch::optim::SGDOptions(0.1));
  auto loss = after.pow(2).mean();
  loss.backward();
  opt.step();
  int64_t changed_b = 0, changed_state = 0;
  for (const auto& p : m->named_parameters()) {
    bool changed = !p.value().detach().equal(snapshot[p.key()]);
    if (!Qwen3VLImpl::owned_elsewhere(p.key())) {
      EXPECT_FALSE(changed) << p.key();
    }
    if (changed && p.key().find(".lora_B.") != std::string::npos) ++changed_b;
    if (changed && p.key().rfind("state_mlp.", 0) == 0) ++changed_state;
  }
  EXPECT_EQ(changed_b, 14);
  EXPECT_EQ(changed_state, 4);
}

TEST(VlmLora, MergeUnmergeAndAdapterFilesRoundTrip) {
  TempDir tmp, adapter;
  write_tiny(tmp.path());
  auto m = load_qwen3vl(tmp.path(), tiny_options(3)).model;
  LoraSpec spec;
  spec.rank = 2;
  spec.alpha = 4;
  spec.dropout = 0.0;
  spec.layers = {2};
  spec.targets = {"q_proj", "v_proj", "down_proj"};
  EXPECT_EQ(apply_lora(*m, spec), 3);
  {
    torch::NoGradGuard no_grad;
    for (auto& [name, t] : lora_parameters(*m)) t.normal_(0, 0.5);  // a trained-looking adapter
  }
  m->eval();
  torch::NoGradGuard no_grad;
  auto in = sample_input(m->config, {{64, 64}}, 3, 10);
  auto with_adapter = m->forward(in).hidden;
  merge_lora(*m);
  EXPECT_TRUE(torch::allclose(m->forward(in).hidden, with_adapter, 1e-4, 1e-4));
  unmerge_lora(*m);
  EXPECT_TRUE(torch::allclose(m->forward(in).hidden, with_adapter, 1e-5, 1e-5));

  save_adapter(*m, adapter.path(), spec, {"state_mlp"});
  auto names = SafetensorsFile::open(adapter.file("adapter_model.safetensors"))->names();
  EXPECT_NE(std::find(names.begin(), names.end(),
                      "base_model.model.model.language_model.layers.2.self_attn.q_proj.lora_A.weight"),
            names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "base_model.model.state_mlp.fc1.weight"), names.end());
  auto fresh = load_qwen3vl(tmp.path(),
                            [] {
                              auto o = tiny_options(3);
                              o.seed = 77;  // a different state MLP, overwritten by the adapter file
                              return o;
                            }())
                   .model;
  fresh->eval();
  auto spec2 = load_adapter(*fresh, adapter.path(), {"state_mlp"});
  EXPECT_EQ(spec2.layers, spec.layers);
  EXPECT_TRUE(torch::allclose(fresh->forward(in).hidden, with_adapter, 1e-6, 1e-6));
  // Strict: a tensor the model does not have is rejected.
  auto bad = load_qwen3vl(tmp.path(), tiny_options(3)).model;
  LoraSpec other = spec;
  other.targets = {"q_proj"};
  apply_lora(*bad, other);
  EXPECT_NE(error_of([&] { load_adapter(*bad, adapter.path(), {"state_mlp"}); }).find("matches no adapter parameter"),
            std::string::npos);
}

}  // namespace
}  // namespace sensvla::vlm

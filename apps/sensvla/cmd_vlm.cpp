// `sensvla vlm ...`: the Qwen3-VL backbone from the command line.
//   make-random  write a random checkpoint in the Hugging Face layout
//                (tiny: tests and the demo; 2b: the real shapes, for benchmarks)
//   check        load a checkpoint strictly through the weight table,
//                optionally truncated, and report what was read
//   forward      run a checkpoint on images + a prompt in the chat template and
//                dump what transformers' forward gives (parity checks)
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/safetensors.h"
#include "core/timer.h"
#include "io/image_codec.h"
#include "text/tokenizer.h"
#include "vlm/image_preprocess.h"
#include "vlm/model.h"
#include "vlm/random_checkpoint.h"

namespace sensvla::cli {
namespace {

torch::Dtype parse_dtype(const std::string& name) {
  if (name == "f32" || name == "float32") return torch::kFloat32;
  if (name == "bf16" || name == "bfloat16") return torch::kBFloat16;
  if (name == "f16" || name == "float16") return torch::kFloat16;
  throw_bad_input("--dtype: expected f32, bf16 or f16, found '" + name + "'");
}

struct MakeRandomArgs {
  std::string preset, out, dtype, tokenizer;
  int64_t layers = 0;
  uint64_t seed = 0;
  int shards = 1;
  bool json = false;
};

void make_random(const MakeRandomArgs& args) {
  // Issue 6 spells the presets qwen3vl-tiny / qwen3vl-2b: accept both.
  MakeRandomArgs a = args;
  if (a.preset.rfind("qwen3vl-", 0) == 0) a.preset = a.preset.substr(8);
  if (a.preset != "tiny" && a.preset != "2b")
    throw_bad_input("--preset: expected tiny or 2b, found '" + a.preset + "'");
  auto config = a.preset == "tiny" ? vlm::tiny_qwen3vl_config(a.layers > 0 ? a.layers : 4) : vlm::qwen3vl_2b_config();
  if (a.preset == "2b" && a.layers > 0) {
    config.text.num_hidden_layers = a.layers;
    config.validate("--layers");
  }
  vlm::RandomCheckpointOptions o;
  o.seed = a.seed;
  o.dtype = parse_dtype(!a.dtype.empty() ? a.dtype : a.preset == "tiny" ? "f32" : "bf16");
  o.shards = a.shards;
  o.tokenizer_json = a.tokenizer;
  Stopwatch timer;
  auto info = vlm::write_random_checkpoint(a.out, config, o);
  if (a.json) {
    nlohmann::json j = {{"out", a.out},
                        {"preset", a.preset},
                        {"files", info.files},
                        {"tensors", info.tensors},
                        {"parameters", info.parameters},
                        {"bytes", info.bytes},
                        {"text_layers", config.text.num_hidden_layers},
                        {"seconds", timer.seconds()}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf(
        "%s: random Qwen3-VL (%s, %lld text layers): %lld tensors, %llu parameters, %llu bytes in %zu file(s)\n",
        a.out.c_str(), a.preset.c_str(), static_cast<long long>(config.text.num_hidden_layers),
        static_cast<long long>(info.tensors), static_cast<unsigned long long>(info.parameters),
        static_cast<unsigned long long>(info.bytes), info.files.size());
  }
}

struct CheckArgs {
  std::string dir, dtype = "f32";
  int64_t layers = 0;
  bool json = false;
};

void check(const CheckArgs& a) {
  vlm::Qwen3VLOptions o;
  o.n_layers = a.layers;
  o.dtype = parse_dtype(a.dtype);
  o.state_mlp_hidden = 0;
  Stopwatch timer;
  auto loaded = vlm::load_qwen3vl(a.dir, o);
  const auto& r = loaded.report;
  if (a.json) {
    nlohmann::json j = {{"dir", a.dir},
                        {"n_layers", loaded.model->n_layers()},
                        {"tensors", r.tensors},
                        {"bytes", r.bytes},
                        {"dropped_tensors", r.dropped},
                        {"unused", r.unused},
                        {"absent_optional", r.absent_optional},
                        {"seconds", timer.seconds()}};
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf(
      "%s: %lld of %lld decoder blocks, %lld tensors (%llu bytes) loaded, %lld tensors of dropped blocks "
      "not read, %zu unused\n",
      a.dir.c_str(), static_cast<long long>(loaded.model->n_layers()),
      static_cast<long long>(loaded.model->config.text.num_hidden_layers), static_cast<long long>(r.tensors),
      static_cast<unsigned long long>(r.bytes), static_cast<long long>(r.dropped), r.unused.size());
  for (const auto& u : r.unused) std::printf("  unused %s\n", u.c_str());
}

struct ForwardArgs {
  std::string dir, prompt, out, dtype = "f32", patch_embed = "conv";
  std::vector<std::string> images;
  int64_t layers = 0;
  bool logits = false, json = false;
};

// PNG or JPEG by signature -> [H, W, 3] uint8, turned upright by a JPEG's
// EXIF orientation (as transformers' image loading does).
torch::Tensor read_image(const std::string& path) {
  std::string bytes = read_file(path);
  const auto* data = reinterpret_cast<const uint8_t*>(bytes.data());
  io::RgbImage image;
  if (bytes.size() >= 8 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0)
    image = io::decode_png(data, bytes.size(), path);
  else if (bytes.size() >= 3 && data[0] == 0xFF && data[1] == 0xD8 && data[2] == 0xFF) {
    image = io::decode_jpeg(data, bytes.size(), path);
    io::apply_exif_orientation(io::jpeg_exif_orientation(data, bytes.size()), &image);
  }
  else
    throw_bad_input(path + ": not a PNG or JPEG file (no PNG or JPEG signature at offset 0)");
  return torch::from_blob(image.pixels.data(), {image.height, image.width, 3}, torch::kUInt8).clone();
}

// One user turn of the Qwen3-VL chat template, the images first, with each
// <|image_pad|> already expanded to the view's merged tokens (what the
// processor tokenises), and the assistant turn opened.
std::string chat_prompt(const std::string& prompt, const std::vector<vlm::Grid>& grids, int64_t merge) {
  std::string text = "<|im_start|>user\n";
  for (const auto& g : grids) {
    text += "<|vision_start|>";
    for (int64_t i = 0; i < g[0] * (g[1] / merge) * (g[2] / merge); ++i) text += "<|image_pad|>";
    text += "<|vision_end|>";
  }
  return text + prompt + "<|im_end|>\n<|im_start|>assistant\n";
}

std::vector<int64_t> prompt_ids(const text::Tokenizer& tok, const std::string& tok_path, const std::string& prompt,
                                const std::vector<vlm::Grid>& grids, const vlm::Qwen3VLConfig& config) {
  for (const auto& section : tok.split_added_tokens(prompt))
    if (section.added_id >= 0)
      throw_bad_input("--prompt: contains the added token '" + std::string(section.text) + "' (id " +
                      std::to_string(section.added_id) + "); the prompt is plain text inside the chat template");
  for (auto [name, id] : {std::pair<const char*, int64_t>{"<|image_pad|>", config.image_token_id},
                          {"<|vision_start|>", config.vision_start_token_id},
                          {"<|vision_end|>", config.vision_end_token_id}}) {
    if (tok.added_token_id(name) != id)
      throw_bad_input(tok_path + ": " + name + " has id " + std::to_string(tok.added_token_id(name)) +
                      ", config.json expects " + std::to_string(id));
  }
  if (tok.added_token_id("<|im_start|>") < 0 || tok.added_token_id("<|im_end|>") < 0)
    throw_bad_input(tok_path + ": no <|im_start|> / <|im_end|> tokens (not a Qwen chat tokenizer)");
  auto ids = tok.encode(chat_prompt(prompt, grids, config.vision.spatial_merge_size));
  return {ids.begin(), ids.end()};
}

void forward(const ForwardArgs& a) {
  Stopwatch timer;
  if (a.dtype != "f32" && a.dtype != "bf16") throw_bad_input("--dtype: expected f32 or bf16, found '" + a.dtype + "'");
  if (a.layers < 0) throw_bad_input("--layers: expected >= 0 (0 = all), found " + std::to_string(a.layers));
  if (a.patch_embed != "conv" && a.patch_embed != "linear")
    throw_bad_input("--patch-embed: expected conv or linear, found '" + a.patch_embed + "'");
  // Everything cheap first, so that a bad image or prompt fails before the load.
  auto config = vlm::load_qwen3vl_config(a.dir);
  std::vector<torch::Tensor> views;
  for (const auto& path : a.images) views.push_back(read_image(path));
  std::vector<vlm::PreprocessedImage> images;
  for (size_t i = 0; i < views.size(); ++i) {
    try {
      images.push_back(vlm::preprocess_image(views[i], config.image));
    } catch (const Error& e) {
      throw_bad_input(a.images[i] + ": " + e.what());
    }
  }
  const std::string tok_path = a.dir + "/tokenizer.json";
  if (!std::filesystem::is_regular_file(tok_path))
    throw_bad_input(tok_path + ": missing (the prompt is tokenised with the checkpoint's tokenizer)");
  auto tok = text::Tokenizer::load(tok_path);

  vlm::BackboneInput in;
  std::vector<torch::Tensor> pixels;
  for (const auto& image : images) {
    pixels.push_back(image.pixel_values);
    in.grids.push_back(image.grid);
  }
  in.pixel_values = torch::cat(pixels, 0);
  in.ids = {prompt_ids(*tok, tok_path, a.prompt, in.grids, config)};

  vlm::Qwen3VLOptions o;
  o.n_layers = a.layers;
  o.dtype = parse_dtype(a.dtype);
  o.state_mlp_hidden = 0;
  o.lm_head = a.logits;
  o.partial_deepstack = true;  // --layers N as transformers' num_hidden_layers = N
  o.exact_patch_embed = a.patch_embed == "conv";  // the reference's Conv3d: bit-identical in bf16
  auto loaded = vlm::load_qwen3vl(a.dir, o);
  torch::InferenceMode no_grad;
  vlm::ForwardTrace trace;
  auto out = loaded.model->forward(in, &trace);

  std::vector<int64_t> thw;
  for (const auto& g : in.grids) thw.insert(thw.end(), g.begin(), g.end());
  std::vector<NamedTensor> tensors = {{"input_ids", torch::tensor(in.ids[0], torch::kInt64)},
                                      {"position_ids", out.position_ids.select(1, 0)},  // [3, T]
                                      {"pixel_values", in.pixel_values},
                                      {"image_grid_thw", torch::tensor(thw, torch::kInt64).view({-1, 3})},
                                      {"image_embeds", trace.image_embeds}};
  for (size_t i = 0; i < trace.hidden_states.size(); ++i)
    tensors.push_back({"hidden_states." + std::to_string(i), trace.hidden_states[i][0]});
  for (size_t k = 0; k < trace.deepstack.size(); ++k)
    tensors.push_back({"deepstack." + std::to_string(k), trace.deepstack[k]});
  if (a.logits) tensors.push_back({"logits", loaded.model->logits(out.hidden[0])});
  save_safetensors(a.out, tensors, {{"format", "pt"}});

  if (a.json) {
    nlohmann::json views_json = nlohmann::json::array();
    for (size_t i = 0; i < views.size(); ++i)
      views_json.push_back({{"path", a.images[i]},
                            {"height", views[i].size(0)},
                            {"width", views[i].size(1)},
                            {"grid_thw", {in.grids[i][0], in.grids[i][1], in.grids[i][2]}}});
    nlohmann::json j = {{"out", a.out},
                        {"tokens", in.ids[0].size()},
                        {"layers", loaded.model->n_layers()},
                        {"hidden_states", trace.hidden_states.size()},
                        {"dtype", a.dtype},
                        {"logits", a.logits},
                        {"images", views_json},
                        {"seconds", timer.seconds()}};
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("%s: %zu tokens (%zu image(s)), %lld decoder layers, %zu hidden states%s, %.2f s\n", a.out.c_str(),
              in.ids[0].size(), views.size(), static_cast<long long>(loaded.model->n_layers()),
              trace.hidden_states.size(), a.logits ? " + logits" : "", timer.seconds());
}

void setup(CLI::App& root) {
  auto* vlm = root.add_subcommand("vlm", "Qwen3-VL backbone: random checkpoints, strict loading, reference forward");
  vlm->require_subcommand(1);

  auto* mk = vlm->add_subcommand("make-random", "Write a random Qwen3-VL checkpoint in the Hugging Face layout");
  auto ma = std::make_shared<MakeRandomArgs>();
  mk->add_option(
        "--preset", ma->preset,
        "tiny (every code path, small widths) or 2b (Qwen3-VL-2B shapes); qwen3vl-tiny / qwen3vl-2b also accepted")
      ->required();
  mk->add_option("--out", ma->out, "output directory")->required();
  mk->add_option("--layers", ma->layers, "decoder layers to write (default: tiny 4, 2b 28)");
  mk->add_option("--seed", ma->seed, "random seed (default 0)");
  mk->add_option("--dtype", ma->dtype, "f32, bf16 or f16 (default: tiny f32, 2b bf16)");
  mk->add_option("--shards", ma->shards, "number of safetensors shards (default 1)");
  mk->add_option("--tokenizer", ma->tokenizer, "tokenizer.json to copy beside the weights");
  mk->add_flag("--json", ma->json, "print one JSON document on stdout");
  mk->callback([ma] { make_random(*ma); });

  auto* ck = vlm->add_subcommand("check", "Load a checkpoint strictly through the weight table and report");
  auto ca = std::make_shared<CheckArgs>();
  ck->add_option("DIR", ca->dir, "Hugging Face checkpoint directory")->required();
  ck->add_option("--layers", ca->layers, "decoder blocks to keep (default: all)");
  ck->add_option("--dtype", ca->dtype, "f32, bf16 or f16 (default f32)");
  ck->add_flag("--json", ca->json, "print one JSON document on stdout");
  ck->callback([ca] { check(*ca); });

  auto* fw = vlm->add_subcommand(
      "forward",
      "Run a checkpoint on images + a prompt (one user turn of the chat template, assistant turn opened) and "
      "write input_ids, position_ids, pixel_values, image_grid_thw, hidden_states.{i} (transformers' "
      "output_hidden_states), image_embeds, deepstack.{k} and optionally logits as safetensors");
  auto fa = std::make_shared<ForwardArgs>();
  fw->add_option("DIR", fa->dir, "Hugging Face checkpoint directory (config, processor config, tokenizer.json)")
      ->required();
  fw->add_option("--image", fa->images, "PNG or JPEG, any size; repeat for several views, in order")->required();
  fw->add_option("--prompt", fa->prompt, "the user's text, after the images")->required();
  fw->add_option("--out", fa->out, "output .safetensors file (written atomically)")->required();
  fw->add_option("--layers", fa->layers, "decoder layers to keep, as num_hidden_layers = N (default: all)");
  fw->add_option("--dtype", fa->dtype, "f32 or bf16 (default f32)");
  fw->add_option("--patch-embed", fa->patch_embed,
                 "conv: transformers' Conv3d (default, bit-identical in bf16) or linear: the policy's faster "
                 "equivalent linear map");
  fw->add_flag("--logits", fa->logits, "also write logits [T, vocab] (lm_head, or embed_tokens when tied)");
  fw->add_flag("--json", fa->json, "print one JSON document on stdout");
  fw->callback([fa] { forward(*fa); });
}

}  // namespace

SENSVLA_COMMAND("vlm", setup);

}  // namespace sensvla::cli

// Reading and writing the Hugging Face config files of Qwen3-VL. Every
// required key that is missing or mistyped is a one-line BadInput naming the
// file and the key path ("config.json: text_config.head_dim: expected an
// integer, found string").
#include "vlm/qwen3vl_config.h"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace sensvla::vlm {
namespace {

using nlohmann::json;

// A json object plus its key path for messages.
struct Section {
  const json& j;
  std::string file;
  std::string path;  // "text_config." or ""

  std::string where(const std::string& key) const { return file + ": " + path + key; }
  bool has(const std::string& key) const { return j.contains(key) && !j.at(key).is_null(); }

  const json& at(const std::string& key) const {
    if (!has(key)) throw_bad_input(where(key) + ": required key is missing");
    return j.at(key);
  }
  int64_t integer(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_number_integer()) throw_bad_input(where(key) + ": expected an integer, found " + v.dump());
    return v.get<int64_t>();
  }
  double number(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_number()) throw_bad_input(where(key) + ": expected a number, found " + v.dump());
    return v.get<double>();
  }
  std::string string(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_string()) throw_bad_input(where(key) + ": expected a string, found " + v.dump());
    return v.get<std::string>();
  }
  bool boolean(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_boolean()) throw_bad_input(where(key) + ": expected true or false, found " + v.dump());
    return v.get<bool>();
  }
  std::vector<int64_t> integers(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_array()) throw_bad_input(where(key) + ": expected a list of integers, found " + v.dump());
    std::vector<int64_t> out;
    for (const auto& e : v) {
      if (!e.is_number_integer()) throw_bad_input(where(key) + ": expected a list of integers, found " + v.dump());
      out.push_back(e.get<int64_t>());
    }
    return out;
  }
  Section sub(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_object()) throw_bad_input(where(key) + ": expected an object");
    return {v, file, path + key + "."};
  }
};

json parse_json(const std::string& text, const std::string& file) {
  try {
    json j = json::parse(text);
    if (!j.is_object()) throw_bad_input(file + ": expected a JSON object at the top level");
    return j;
  } catch (const json::parse_error& e) {
    throw_bad_input(file + ": invalid JSON: " + e.what());
  }
}

TextConfig parse_text(const Section& s) {
  TextConfig t;
  t.hidden_size = s.integer("hidden_size");
  t.num_hidden_layers = s.integer("num_hidden_layers");
  t.num_attention_heads = s.integer("num_attention_heads");
  t.num_key_value_heads = s.integer("num_key_value_heads");
  t.head_dim = s.integer("head_dim");
  t.intermediate_size = s.integer("intermediate_size");
  t.vocab_size = s.integer("vocab_size");
  t.rms_norm_eps = s.number("rms_norm_eps");
  if (s.has("hidden_act")) t.hidden_act = s.string("hidden_act");
  if (s.has("attention_bias")) t.attention_bias = s.boolean("attention_bias");
  // Older configs: rope_theta beside rope_scaling; newer: both inside rope_parameters.
  std::string rope_key = s.has("rope_parameters") ? "rope_parameters" : "rope_scaling";
  Section rope = s.sub(rope_key);
  t.rope_theta = rope.has("rope_theta") ? rope.number("rope_theta") : s.number("rope_theta");
  t.mrope_section = rope.integers("mrope_section");
  // Absent means interleaved: Qwen3-VL has no other layout.
  t.mrope_interleaved = rope.has("mrope_interleaved") ? rope.boolean("mrope_interleaved") : true;
  return t;
}

VisionConfig parse_vision(const Section& s) {
  VisionConfig v;
  v.depth = s.integer("depth");
  v.hidden_size = s.integer("hidden_size");
  v.num_heads = s.integer("num_heads");
  v.intermediate_size = s.integer("intermediate_size");
  if (s.has("in_channels")) v.in_channels = s.integer("in_channels");
  v.patch_size = s.integer("patch_size");
  v.temporal_patch_size = s.integer("temporal_patch_size");
  v.spatial_merge_size = s.integer("spatial_merge_size");
  v.out_hidden_size = s.integer("out_hidden_size");
  v.num_position_embeddings = s.integer("num_position_embeddings");
  v.deepstack_visual_indexes = s.integers("deepstack_visual_indexes");
  v.hidden_act = s.string("hidden_act");
  // transformers 5 writes {"rope_type": "axial", "rope_theta": 10000.0}; older configs have neither.
  if (s.has("rope_parameters")) {
    Section rope = s.sub("rope_parameters");
    if (rope.has("rope_theta")) v.rope_theta = rope.number("rope_theta");
  } else if (s.has("rope_theta")) {
    v.rope_theta = s.number("rope_theta");
  }
  return v;
}

ImageConfig parse_image(const Section& s) {
  ImageConfig c;
  // As Qwen2VLImageProcessor.__init__: "size" first, then the older
  // min_pixels / max_pixels keys override it when present.
  bool old_keys = s.has("min_pixels") && s.has("max_pixels");
  if (s.has("size") || !old_keys) {
    Section size = s.sub("size");
    c.min_pixels = size.integer("shortest_edge");
    c.max_pixels = size.integer("longest_edge");
  }
  if (s.has("min_pixels")) c.min_pixels = s.integer("min_pixels");
  if (s.has("max_pixels")) c.max_pixels = s.integer("max_pixels");
  // 3 = PIL.Image.BICUBIC, the class default; the only filter implemented.
  if (s.has("resample") && s.integer("resample") != 3)
    throw_bad_input(s.where("resample") + ": only 3 (bicubic) is supported, found " + s.at("resample").dump());
  for (const char* flag : {"do_resize", "do_rescale", "do_normalize", "do_convert_rgb"})
    if (s.has(flag) && !s.boolean(flag)) throw_bad_input(s.where(flag) + ": only true is supported");
  c.patch_size = s.integer("patch_size");
  c.temporal_patch_size = s.integer("temporal_patch_size");
  c.merge_size = s.integer("merge_size");
  for (const char* key : {"image_mean", "image_std"}) {
    const json& v = s.at(key);
    if (!v.is_array() || v.size() != 3) throw_bad_input(s.where(key) + ": expected 3 numbers, found " + v.dump());
    auto& dst = std::string(key) == "image_mean" ? c.image_mean : c.image_std;
    for (size_t i = 0; i < 3; ++i) {
      if (!v[i].is_number()) throw_bad_input(s.where(key) + ": expected 3 numbers, found " + v.dump());
      dst[i] = v[i].get<double>();
    }
  }
  if (s.has("rescale_factor")) c.rescale_factor = s.number("rescale_factor");
  return c;
}

void check(bool ok, const std::string& where, const std::string& what) {
  if (!ok) throw_bad_input(where + ": " + what);
}

}  // namespace

int64_t VisionConfig::pos_side() const { return std::llround(std::sqrt(static_cast<double>(num_position_embeddings))); }

void Qwen3VLConfig::validate(const std::string& source) const {
  const std::string tc = source + ": text_config.", vc = source + ": vision_config.";
  for (auto [name, value] : {std::pair{"hidden_size", text.hidden_size},
                             {"num_hidden_layers", text.num_hidden_layers},
                             {"num_attention_heads", text.num_attention_heads},
                             {"head_dim", text.head_dim},
                             {"num_key_value_heads", text.num_key_value_heads},
                             {"intermediate_size", text.intermediate_size},
                             {"vocab_size", text.vocab_size}})
    check(value > 0, tc + name, "expected > 0, found " + std::to_string(value));
  check(text.num_attention_heads % text.num_key_value_heads == 0, tc + "num_key_value_heads",
        "expected a divisor of num_attention_heads " + std::to_string(text.num_attention_heads) + ", found " +
            std::to_string(text.num_key_value_heads));
  check(text.head_dim % 2 == 0, tc + "head_dim", "expected an even value, found " + std::to_string(text.head_dim));
  int64_t slots = 0;
  for (int64_t s : text.mrope_section) slots += s;
  check(text.mrope_section.size() == 3 && slots == text.head_dim / 2, tc + "rope mrope_section",
        "expected 3 values summing to head_dim / 2 = " + std::to_string(text.head_dim / 2));
  // Interleaving puts H on slots 1, 4, 7, ... below 3·sections[1]; those must exist.
  check(text.mrope_section.size() == 3 && 3 * std::max(text.mrope_section[1], text.mrope_section[2]) <= slots,
        tc + "rope mrope_section", "interleaved sections need 3 * max(h, w) <= head_dim / 2");
  check(text.mrope_interleaved, tc + "rope mrope_interleaved", "only the interleaved layout (true) is implemented");
  check(!text.attention_bias, tc + "attention_bias", "Qwen3 attention has no bias; true is not supported");
  check(text.hidden_act == "silu", tc + "hidden_act", "expected \"silu\", found \"" + text.hidden_act + "\"");
  check(text.rope_theta > 0, tc + "rope_theta", "expected > 0");

  for (auto [name, value] : {std::pair{"depth", vision.depth},
                             {"hidden_size", vision.hidden_size},
                             {"num_heads", vision.num_heads},
                             {"intermediate_size", vision.intermediate_size},
                             {"patch_size", vision.patch_size},
                             {"temporal_patch_size", vision.temporal_patch_size},
                             {"spatial_merge_size", vision.spatial_merge_size}})
    check(value > 0, vc + name, "expected > 0, found " + std::to_string(value));
  check(vision.hidden_size % vision.num_heads == 0 && vision.head_dim() % 4 == 0, vc + "num_heads",
        "head_dim = hidden_size / num_heads must be a multiple of 4 (2-D rotary)");
  check(vision.out_hidden_size == text.hidden_size, vc + "out_hidden_size",
        "expected text_config.hidden_size " + std::to_string(text.hidden_size) + ", found " +
            std::to_string(vision.out_hidden_size));
  int64_t side = vision.pos_side();
  check(side * side == vision.num_position_embeddings && side >= 2, vc + "num_position_embeddings",
        "expected a square >= 4, found " + std::to_string(vision.num_position_embeddings));
  check(vision.rope_theta > 0, vc + "rope_parameters.rope_theta", "expected > 0");
  check(vision.hidden_act == "gelu_pytorch_tanh" || vision.hidden_act == "gelu", vc + "hidden_act",
        "expected \"gelu_pytorch_tanh\" or \"gelu\", found \"" + vision.hidden_act + "\"");
  int64_t previous = -1;
  for (int64_t i : vision.deepstack_visual_indexes) {
    check(i > previous && i < vision.depth, vc + "deepstack_visual_indexes",
          "expected increasing block indexes below depth " + std::to_string(vision.depth));
    previous = i;
  }

  const std::string ic = source + ": preprocessor_config.json: ";
  check(image.patch_size == vision.patch_size && image.merge_size == vision.spatial_merge_size &&
            image.temporal_patch_size == vision.temporal_patch_size,
        ic + "patch_size/merge_size/temporal_patch_size", "expected to agree with config.json vision_config");
  check(image.min_pixels > 0 && image.max_pixels >= image.min_pixels, ic + "size",
        "expected 0 < min_pixels <= max_pixels");
  for (double s : image.image_std) check(s > 0, ic + "image_std", "expected positive values");
}

Qwen3VLConfig parse_qwen3vl_config(const std::string& config_json, const std::string& preprocessor_json,
                                   const std::string& source, const std::string& image_file) {
  json cj = parse_json(config_json, source + "/config.json");
  json pj = parse_json(preprocessor_json, source + "/" + image_file);
  Section top{cj, source + "/config.json", ""};
  Qwen3VLConfig c;
  if (top.has("architectures")) {
    const json& a = top.at("architectures");
    bool ok = a.is_array() && !a.empty() && a[0] == "Qwen3VLForConditionalGeneration";
    check(ok, top.where("architectures"), "expected [\"Qwen3VLForConditionalGeneration\"], found " + a.dump());
  }
  Section text = top.sub("text_config");
  c.text = parse_text(text);
  c.vision = parse_vision(top.sub("vision_config"));
  c.image = parse_image(Section{pj, source + "/" + image_file, ""});
  // Tying is the top-level key (Qwen3VLConfig's, default false); transformers
  // ignores a copy in text_config, and so do we.
  c.tie_word_embeddings = top.has("tie_word_embeddings") && top.boolean("tie_word_embeddings");
  for (const char* key : {"torch_dtype", "dtype"}) {
    if (top.has(key))
      c.torch_dtype = top.string(key);
    else if (text.has(key))
      c.torch_dtype = text.string(key);
  }
  if (top.has("image_token_id")) c.image_token_id = top.integer("image_token_id");
  if (top.has("video_token_id")) c.video_token_id = top.integer("video_token_id");
  if (top.has("vision_start_token_id")) c.vision_start_token_id = top.integer("vision_start_token_id");
  if (top.has("vision_end_token_id")) c.vision_end_token_id = top.integer("vision_end_token_id");
  c.validate(source);
  return c;
}

Qwen3VLConfig load_qwen3vl_config(const std::string& dir) {
  // transformers' order: a nested "image_processor" in processor_config.json
  // (what save_pretrained writes since 5.0), else preprocessor_config.json.
  const std::string nested = dir + "/processor_config.json";
  if (std::filesystem::is_regular_file(nested)) {
    json pj = parse_json(read_file(nested), nested);
    if (pj.contains("image_processor")) {
      if (!pj.at("image_processor").is_object()) throw_bad_input(nested + ": image_processor: expected an object");
      return parse_qwen3vl_config(read_file(dir + "/config.json"), pj.at("image_processor").dump(), dir,
                                  "processor_config.json: image_processor");
    }
  }
  return parse_qwen3vl_config(read_file(dir + "/config.json"), read_file(dir + "/preprocessor_config.json"), dir);
}

std::string qwen3vl_config_json(const Qwen3VLConfig& c) {
  const TextConfig& t = c.text;
  const VisionConfig& v = c.vision;
  json text = {
      {"model_type", "qwen3_vl_text"},
      {"hidden_size", t.hidden_size},
      {"num_hidden_layers", t.num_hidden_layers},
      {"num_attention_heads", t.num_attention_heads},
      {"num_key_value_heads", t.num_key_value_heads},
      {"head_dim", t.head_dim},
      {"intermediate_size", t.intermediate_size},
      {"vocab_size", t.vocab_size},
      {"rms_norm_eps", t.rms_norm_eps},
      {"hidden_act", t.hidden_act},
      {"attention_bias", t.attention_bias},
      {"rope_theta", t.rope_theta},
      {"rope_scaling",
       {{"rope_type", "default"}, {"mrope_interleaved", t.mrope_interleaved}, {"mrope_section", t.mrope_section}}},
      {"tie_word_embeddings", c.tie_word_embeddings},
      {"dtype", c.torch_dtype}};
  json vision = {{"model_type", "qwen3_vl_vision"},
                 {"depth", v.depth},
                 {"hidden_size", v.hidden_size},
                 {"num_heads", v.num_heads},
                 {"intermediate_size", v.intermediate_size},
                 {"in_channels", v.in_channels},
                 {"patch_size", v.patch_size},
                 {"temporal_patch_size", v.temporal_patch_size},
                 {"spatial_merge_size", v.spatial_merge_size},
                 {"out_hidden_size", v.out_hidden_size},
                 {"num_position_embeddings", v.num_position_embeddings},
                 {"deepstack_visual_indexes", v.deepstack_visual_indexes},
                 {"hidden_act", v.hidden_act},
                 {"rope_parameters", {{"rope_type", "axial"}, {"rope_theta", v.rope_theta}}}};
  json top = {{"architectures", {"Qwen3VLForConditionalGeneration"}},
              {"model_type", "qwen3_vl"},
              {"text_config", text},
              {"vision_config", vision},
              {"tie_word_embeddings", c.tie_word_embeddings},
              {"dtype", c.torch_dtype},
              {"image_token_id", c.image_token_id},
              {"video_token_id", c.video_token_id},
              {"vision_start_token_id", c.vision_start_token_id},
              {"vision_end_token_id", c.vision_end_token_id}};
  return top.dump(2) + "\n";
}

std::string qwen3vl_preprocessor_json(const Qwen3VLConfig& c) {
  const ImageConfig& i = c.image;
  json j = {{"image_processor_type", "Qwen2VLImageProcessorFast"},
            {"processor_class", "Qwen3VLProcessor"},
            {"size", {{"shortest_edge", i.min_pixels}, {"longest_edge", i.max_pixels}}},
            {"patch_size", i.patch_size},
            {"temporal_patch_size", i.temporal_patch_size},
            {"merge_size", i.merge_size},
            {"image_mean", i.image_mean},
            {"image_std", i.image_std},
            {"rescale_factor", i.rescale_factor},
            {"do_resize", true},
            {"do_rescale", true},
            {"do_normalize", true},
            {"do_convert_rgb", true}};
  return j.dump(2) + "\n";
}

}  // namespace sensvla::vlm

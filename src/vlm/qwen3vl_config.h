// Architecture of a Qwen3-VL checkpoint, read from its Hugging Face
// config.json (text_config + vision_config + special token ids) and
// preprocessor_config.json (resizing and normalisation). Torch-free.
//
// Nothing here has a default taken from `configuration_qwen3_vl.py`: those
// class defaults describe larger models. Every field is read from the files,
// and the few optional keys that may be absent say what they fall back to.
// The writers produce the same layout for random checkpoints.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace sensvla::vlm {

struct TextConfig {
  int64_t hidden_size = 0;  // D
  int64_t num_hidden_layers = 0;
  int64_t num_attention_heads = 0;  // H query heads
  int64_t num_key_value_heads = 0;  // KV heads; each serves H / KV query heads
  int64_t head_dim = 0;             // Dh; H * Dh need not equal D
  int64_t intermediate_size = 0;    // SwiGLU width
  int64_t vocab_size = 0;
  double rms_norm_eps = 1e-6;
  double rope_theta = 0;
  std::vector<int64_t> mrope_section;  // frequency slots for (t, h, w); sums to Dh / 2
  bool mrope_interleaved = true;       // the only layout implemented; false is rejected
  bool attention_bias = false;         // Qwen3 has none; true is rejected
  std::string hidden_act = "silu";
};

struct VisionConfig {
  int64_t depth = 0;
  int64_t hidden_size = 0;  // Dv
  int64_t num_heads = 0;
  int64_t intermediate_size = 0;
  int64_t in_channels = 3;
  int64_t patch_size = 0;                         // pixels per patch side
  int64_t temporal_patch_size = 0;                // frames per patch (a still image is repeated)
  int64_t spatial_merge_size = 0;                 // patches per merged-token side
  int64_t out_hidden_size = 0;                    // merger output = text hidden size
  int64_t num_position_embeddings = 0;            // a square table, side sqrt(n)
  std::vector<int64_t> deepstack_visual_indexes;  // ViT blocks tapped for DeepStack
  std::string hidden_act;                         // block MLP: gelu_pytorch_tanh or gelu
  double rope_theta = 10000;                      // 2-D rotary base: rope_parameters.rope_theta, else 10000

  int64_t patch_dim() const { return in_channels * temporal_patch_size * patch_size * patch_size; }
  int64_t head_dim() const { return hidden_size / num_heads; }
  int64_t merge_unit() const { return spatial_merge_size * spatial_merge_size; }
  int64_t pos_side() const;  // sqrt(num_position_embeddings)
};

// The image processor's config (Qwen2VLImageProcessor, both backends): the
// "image_processor" object of processor_config.json (what transformers 5
// saves) or, without one, preprocessor_config.json (the hub layout), in
// transformers' order of preference. Resampling is bicubic; the do_* flags
// must be true (or absent): nothing else is implemented.
struct ImageConfig {
  int64_t min_pixels = 0;  // "size.shortest_edge", overridden by "min_pixels" when present: an area, not a side
  int64_t max_pixels = 0;  // "size.longest_edge", overridden by "max_pixels"
  int64_t patch_size = 0;
  int64_t temporal_patch_size = 0;
  int64_t merge_size = 0;
  std::array<double, 3> image_mean{};
  std::array<double, 3> image_std{};
  double rescale_factor = 1.0 / 255.0;

  int64_t factor() const { return patch_size * merge_size; }  // 32 for Qwen3-VL
};

struct Qwen3VLConfig {
  TextConfig text;
  VisionConfig vision;
  ImageConfig image;
  // Top-level key only, false when absent: what transformers reads (a
  // text_config copy of the key is ignored there too).
  bool tie_word_embeddings = false;
  std::string torch_dtype = "bfloat16";  // as stored; informational
  int64_t image_token_id = 151655;
  int64_t video_token_id = 151656;
  int64_t vision_start_token_id = 151652;
  int64_t vision_end_token_id = 151653;

  void validate(const std::string& source) const;  // BadInput naming the key
};

// `source` names the directory in messages, `image_file` the file the image
// processor's JSON object came from. Accepts `rope_scaling` (older) and
// `rope_parameters` (newer, with rope_theta inside) spellings.
Qwen3VLConfig parse_qwen3vl_config(const std::string& config_json, const std::string& preprocessor_json,
                                   const std::string& source,
                                   const std::string& image_file = "preprocessor_config.json");
// Reads DIR/config.json and the image processor config: DIR/processor_config.json's
// "image_processor" when that file has one, else DIR/preprocessor_config.json.
Qwen3VLConfig load_qwen3vl_config(const std::string& dir);

// The Hugging Face files for a config (what random checkpoints write).
std::string qwen3vl_config_json(const Qwen3VLConfig& config);
std::string qwen3vl_preprocessor_json(const Qwen3VLConfig& config);

}  // namespace sensvla::vlm

// Typed configuration: plain structs with defaults, read from TOML
// (configs/*.toml) and stored as JSON beside checkpoints. Torch-free.
//
// Each section lists its fields once, in visit(); the readers and writers in
// config.cpp walk that list, so an unknown key anywhere is an error that
// names it and suggests the closest known key, and every value is
// type-checked and then validated with a message naming key and value.
// Defaults are the paper's (SPEC §3–6, `sensvla-2b`); configs/tiny.toml
// shrinks the sizes so the same code paths train on two CPU cores.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace sensvla {

// How recordings become samples (SPEC §1, §3).
struct DataConfig {
  double control_hz = 25.0;        // /vehicle/command rate; one sample per tick
  int chunk_length = 10;           // A: actions per chunk
  int chunk_stride = 5;            // ticks between chunk steps (0.2 s)
  int history_length = 10;         // past states, excluding the current one
  int history_stride = 5;          // ticks between history states (2 s of past)
  double lidar_window_s = 0.5;     // sweeps with stamp in (t0 - window, t0]
  int min_lidar_sweeps = 4;        // per lidar inside the window
  double camera_max_age_s = 0.1;   // latest frame at or before t0, at most this old
  double sensor_tolerance_s = 0.02;  // IMU/odom/joint sample distance from a needed tick
  double val_fraction = 0.2;       // sequence-level split (data/split.h): checkpoint selection
  double test_fraction = 0.2;      // held out for the report; a checkpoint saved without it had none (0)
  int64_t split_seed = 0;

  template <class V> void visit(V& v) {
    v("control_hz", control_hz); v("chunk_length", chunk_length); v("chunk_stride", chunk_stride);
    v("history_length", history_length); v("history_stride", history_stride);
    v("lidar_window_s", lidar_window_s); v("min_lidar_sweeps", min_lidar_sweeps);
    v("camera_max_age_s", camera_max_age_s); v("sensor_tolerance_s", sensor_tolerance_s);
    v("val_fraction", val_fraction); v("test_fraction", test_fraction); v("split_seed", split_seed);
  }
  void validate() const;
};

// Qwen3-VL context stream (SPEC §4.1). Architecture sizes come from the
// checkpoint's config.json, not from here.
struct VlmConfig {
  std::string checkpoint;          // Hugging Face directory; empty = user must provide
  int n_layers = 14;               // decoder blocks kept (>= 3 for DeepStack)
  int lora_rank = 16;
  double lora_alpha = 16.0;
  double lora_dropout = 0.05;
  int lora_layers = 8;             // LoRA in the last N kept blocks
  std::vector<std::string> lora_targets = {"q_proj", "k_proj", "v_proj", "o_proj",
                                           "gate_proj", "up_proj", "down_proj"};
  int64_t image_max_pixels = 448 * 448;  // per view; 448x448 gives 196 visual tokens
  int state_mlp_hidden = 512;      // state token MLP: 20 -> hidden -> decoder width

  template <class V> void visit(V& v) {
    v("checkpoint", checkpoint); v("n_layers", n_layers); v("lora_rank", lora_rank);
    v("lora_alpha", lora_alpha); v("lora_dropout", lora_dropout); v("lora_layers", lora_layers);
    v("lora_targets", lora_targets); v("image_max_pixels", image_max_pixels);
    v("state_mlp_hidden", state_mlp_hidden);
  }
  void validate() const;
};

// State-history encoder (SPEC §4.2).
struct HistoryConfig {
  std::vector<int> channels = {64, 128, 256};  // the three conv stages
  int tokens = 8;                  // 1 = mean-pooled token, else Perceiver latents
  int resampler_depth = 1;

  template <class V> void visit(V& v) {
    v("channels", channels); v("tokens", tokens); v("resampler_depth", resampler_depth);
  }
  void validate() const;
};

// PointPillars encoder up to the BEV map (pointpillars.md). The default grid
// covers 40 m ahead and 30 m behind lidar_front (the rear lidar sits about
// 4 m behind it) and +-25.6 m to the sides: the loader's working envelope
// for a 2 s horizon, in 0.2 m pillars.
struct LidarConfig {
  double x_min = -30.4, x_max = 40.0;
  double y_min = -25.6, y_max = 25.6;
  double z_min = -3.0, z_max = 5.0;
  double pillar_size = 0.2;
  int max_points_per_pillar = 20;
  int max_pillars = 30000;
  int pfn_channels = 64;
  std::vector<int> layer_nums = {3, 5, 5};
  std::vector<int> layer_strides = {2, 2, 2};
  std::vector<int> num_filters = {64, 128, 256};
  std::vector<int> upsample_strides = {1, 2, 4};
  std::vector<int> upsample_filters = {128, 128, 128};

  template <class V> void visit(V& v) {
    v("x_min", x_min); v("x_max", x_max); v("y_min", y_min); v("y_max", y_max);
    v("z_min", z_min); v("z_max", z_max); v("pillar_size", pillar_size);
    v("max_points_per_pillar", max_points_per_pillar); v("max_pillars", max_pillars);
    v("pfn_channels", pfn_channels); v("layer_nums", layer_nums); v("layer_strides", layer_strides);
    v("num_filters", num_filters); v("upsample_strides", upsample_strides);
    v("upsample_filters", upsample_filters);
  }
  void validate() const;
  int grid_x() const;  // cells along x
  int grid_y() const;
};

// BEV tokens handed to the action expert (SPEC §4.3).
struct BevConfig {
  int tokens = 32;
  int resampler_depth = 2;
  double token_dropout = 0.1;      // training only

  template <class V> void visit(V& v) {
    v("tokens", tokens); v("resampler_depth", resampler_depth); v("token_dropout", token_dropout);
  }
  void validate() const;
};

// Action expert (SPEC §4.4).
struct ExpertConfig {
  int width = 384;
  int heads = 8;
  double dropout = 0.2;
  int layers = 5;                  // layer 0 bidirectional, then causal + cross
  std::vector<std::string> cross_sources = {"vlm", "bev", "both", "both"};  // one per layer 1..
  int time_embed_dim = 256;        // sinusoidal features before the MLP

  template <class V> void visit(V& v) {
    v("width", width); v("heads", heads); v("dropout", dropout); v("layers", layers);
    v("cross_sources", cross_sources); v("time_embed_dim", time_embed_dim);
  }
  void validate() const;
};

// Flow matching (SPEC §5). t = 1 is noise, t = 0 is data.
struct FlowConfig {
  double beta_a = 2.0, beta_b = 5.0;  // t ~ Beta(a, b) in training
  std::vector<double> loss_weights = {1, 1, 1, 1, 1, 1};  // per action component
  std::string solver = "midpoint";    // euler | midpoint
  int steps = 10;                     // midpoint: 2 expert evaluations per step
  int64_t noise_seed = 0;             // evaluation sampling noise

  template <class V> void visit(V& v) {
    v("beta_a", beta_a); v("beta_b", beta_b); v("loss_weights", loss_weights);
    v("solver", solver); v("steps", steps); v("noise_seed", noise_seed);
  }
  void validate() const;
};

// Training recipe (SPEC §6).
struct TrainConfig {
  double lr_expert = 1e-5;         // expert, BEV heads, state MLP, history encoder
  double lr_bev_resampler = 3e-6;
  double lr_lora = 1e-6;
  double weight_decay = 1e-3;
  double warmup_fraction = 0.05;   // linear warm-up, then cosine decay
  int batch_size = 16;
  int grad_accum = 2;
  int epochs = 30;
  // LoRA is frozen for the first round(share * steps) optimizer steps. The
  // paper freezes it for 1 of 30 epochs; as a share, any schedule (a
  // 4,000-step demo as much as 30 epochs) freezes the same part of its run.
  double lora_freeze_share = 1.0 / 30.0;
  double ema_decay = 0.999;
  bool bf16 = true;                // autocast (CUDA; CPU runs fp32)
  double history_step_dropout = 0.1;
  double history_full_dropout = 0.05;
  int keep_last = 3;               // step-N checkpoints kept
  int64_t seed = 0;

  template <class V> void visit(V& v) {
    v("lr_expert", lr_expert); v("lr_bev_resampler", lr_bev_resampler); v("lr_lora", lr_lora);
    v("weight_decay", weight_decay); v("warmup_fraction", warmup_fraction);
    v("batch_size", batch_size); v("grad_accum", grad_accum); v("epochs", epochs);
    v("lora_freeze_share", lora_freeze_share); v("ema_decay", ema_decay); v("bf16", bf16);
    v("history_step_dropout", history_step_dropout); v("history_full_dropout", history_full_dropout);
    v("keep_last", keep_last); v("seed", seed);
  }
  void validate() const;
};

struct Config {
  std::string name = "sensvla-2b";
  DataConfig data;
  VlmConfig vlm;
  HistoryConfig history;
  LidarConfig lidar;
  BevConfig bev;
  ExpertConfig expert;
  FlowConfig flow;
  TrainConfig train;

  template <class V> void visit(V& v) {
    v("name", name);
    v.section("data", data); v.section("vlm", vlm); v.section("history", history);
    v.section("lidar", lidar); v.section("bev", bev); v.section("expert", expert);
    v.section("flow", flow); v.section("train", train);
  }
  void validate() const;
};

// Parses TOML text; `source` names it in messages. Applies each override
// ("expert.width=128", value in TOML syntax) after the file, then validates.
// Throws BadInput: "<source>: key 'expert.widht': unknown key (did you mean 'expert.width'?)".
Config parse_config(const std::string& text, const std::string& source,
                    const std::vector<std::string>& overrides = {});
Config load_config(const std::string& path, const std::vector<std::string>& overrides = {});

// JSON form for checkpoints and --json output; the reader is as strict as TOML.
std::string config_to_json(const Config& config);
Config config_from_json(const std::string& text, const std::string& source);

// The first key (dotted path) where two JSON documents differ, with both
// values and the names of the two sides, e.g. "train.lr_expert: checkpoint
// 0.001, now 0.5" (a key one side lacks is "absent" there); "" when equal.
std::string json_difference(const nlohmann::json& a, const nlohmann::json& b, const std::string& a_name,
                            const std::string& b_name);
// The same for two configs (their config_to_json documents): how a resumed
// run, a loaded encoder or a saved one is checked against its config.
std::string config_difference(const Config& a, const Config& b, const std::string& a_name, const std::string& b_name);

// Closest candidate by edit distance, or "" when none is reasonably close.
std::string closest_match(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace sensvla

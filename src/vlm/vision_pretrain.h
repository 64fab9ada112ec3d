// `sensvla pretrain-vision`: the Qwen3-VL vision tower learns to see the
// simulated sites from the simulator's camera labels (issue 35; docs/vlm.md
// "Vision pretraining"), standing in for the web-scale pretraining no
// weights of which can be had here.
//
//   camera frames (JPEG) + /ground_truth/camera_{front,rear}/labels of the
//   dataset's train split, paired by stamp (every frame_stride-th pair)
//   -> preprocess as the policy does (smart_resize within image_max_pixels,
//      patchify) and pool each label image onto the merged-token grid:
//      per token the class distribution of its pixels and the mean
//      log(1 + depth) of those that hit something
//   -> train visual.* + a light dense head (final merger output -> GELU MLP
//      -> 6 class logits + 1 log-depth) with soft cross-entropy + masked
//      smooth-L1 (AdamW, 5 % warm-up, cosine decay)
//   -> validate on the val split: token mIoU (argmax vs majority class) and
//      depth error
//   -> OUT: VLM_DIR's files with model.safetensors rewritten (the trained
//      visual.* in the checkpoint's dtype, every other tensor as it was),
//      metrics.json; the head is discarded. OUT.checkpoint/ holds the
//      training state every checkpoint_every steps; resume continues it.
//
// Legend: B frames per step, M merged tokens of a frame, Do merger width,
// K = 6 classes (sim::Material ids, 0 = nothing hit).
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace sensvla::vlm {

struct PretrainVisionOptions {
  std::string data_dir, vlm_dir, out_dir;
  std::string split_file;          // optional split file (data/split.h); else the hash split below
  double val_fraction = 0.2, test_fraction = 0.2;  // DataConfig's defaults; test frames are never read
  int64_t split_seed = 0;
  // 200 steps of 8 frames: on a tiny tower the label loss has roughly
  // halved by then (docs/vlm.md), about a minute on the VM.
  int64_t steps = 200;
  int64_t batch = 8;
  double lr = 5e-4;                // peak; 5 % linear warm-up, cosine decay to 5 % of it
  double depth_weight = 1.0;       // of the smooth-L1 log-depth term against the class term
  uint64_t seed = 0;               // head weights, frame order
  int64_t frame_stride = 3;        // every N-th labelled frame of a camera (consecutive frames are near copies)
  int64_t max_pixels = 448 * 448;  // per view, as VlmConfig::image_max_pixels
  int64_t head_hidden = 64;
  int64_t val_frames = 200;        // spread over the val split
  int64_t checkpoint_every = 50;   // 0: never
  bool resume = false;
  int threads = 0;                 // torch intra-op threads (0: LibTorch's default)
  bool quiet = false;              // no progress bar
};

// Everything, then the summary that is also OUT/metrics.json:
// {"steps", "batch", "lr", "seed", "vlm", "out", "classes",
//  "frames": {"train", "val", "recordings_without_labels"}, "tokens_per_frame",
//  "loss": {"first", "last", "curve": [{"step", "total", "cls", "depth"}]},
//  "val": {"mean_iou", "iou": {class: IoU or null}, "depth_mae_m", "depth_abs_rel", "tokens"},
//  "val_before": the same for the tower as loaded,
//  "seconds": {"load", "train", "validation", "total"}, "resumed_from"}
// BadInput (one line) for any bad flag, directory or recording, before training.
nlohmann::json pretrain_vision(const PretrainVisionOptions& options);

}  // namespace sensvla::vlm

// `sensvla pretrain-bev`: the encoder's pretraining task (issue 8) from a
// dataset directory to an encoder directory.
//
//   index the dataset (data/dataset.h) and its /ground_truth/bev maps
//   -> train encoder + BevHead on the train split (AdamW, linear warm-up
//      then cosine decay, batches built on worker threads)
//   -> precise BatchNorm statistics over training batches (bev_pretrain.h)
//   -> validate in eval mode on samples spread over the val split
//   -> OUT/encoder.safetensors + OUT/config.json (lidar/encoder_io.h: what
//      load_encoder and policy::build_policy_model's bev_dir read),
//      OUT/bev_head.safetensors, OUT/metrics.json,
//      all written into a staging directory renamed to OUT at the end;
//      during training OUT.checkpoint/ holds the state --resume continues from.
//
// Every check on the input (flags, config, data, ground truth, the --out
// path) runs before training, so bad input fails in seconds and leaves
// nothing behind; a failure later leaves no OUT either.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "core/config.h"

namespace sensvla::lidar {

struct PretrainBevOptions {
  Config config;                 // the encoder reads `lidar`, the samples `data`
  std::string data_dir, out_dir;
  std::string split_file;        // optional {"train": [...], "val": [...]}
  // 300 steps of 8 samples: on the demo data (tiny config, 2 CPU cores) the
  // validation IoU has mostly levelled off by then and the whole command
  // stays within its ~3 minute share of `make demo` (docs/lidar.md).
  int64_t steps = 300;
  int64_t batch = 8;
  double lr = 2e-3;              // peak; 5 % linear warm-up, cosine decay to 5 % of it
  uint64_t seed = 0;             // weights, sample order
  // Draw training batches evenly over the task groups (loading / driving):
  // the hash split of a small mixed dataset can leave one group with a
  // single training recording, and tunnels (mostly wall) would then teach
  // "no returns = wall" to the loading sites too (docs/lidar.md).
  bool balance_task_groups = true;
  int64_t val_every = 0;         // > 0: also validate every N steps (running BN statistics)
  int64_t val_samples = 200;     // spread evenly over the val split
  int64_t bn_batches = 12;       // training batches for the precise BatchNorm statistics
  int64_t head_hidden = 32;
  double max_label_age_s = 0.2;  // a map at most two front sweeps older than t0
  int workers = 2;               // batch-building threads
  int threads = 0;               // torch intra-op threads (0: LibTorch's default)
  bool quiet = false;            // no progress bar
  // Every N steps the whole training state (weights, BatchNorm statistics,
  // AdamW moments, step, losses) is written atomically to OUT.checkpoint/;
  // `resume` continues from it exactly, and a finished run removes it.
  int64_t checkpoint_every = 100;
  bool resume = false;
};

// Runs everything and returns the summary that is also OUT/metrics.json:
// {"steps", "batch", "lr", "seed", "balance_task_groups", "config", "bev_shape", "label_cell_m",
//  "samples": {"train", "val", "val_evaluated", "unlabelled": {"train", "val"},
//              "recordings_without_ground_truth", "val_recordings"},
//  "loss": {"first", "last", "curve": [{"step", "total", "occupancy", "cls", "height"}]},
//  "val": {"occupancy_iou", "iou": {"pile", "wall", "dump_target", "rock"}, "mean_iou",
//          "height_mae_m", "cells", "occupied_fraction",
//          "class_cells": {class: {"labels", "predicted"}},
//          "by_task_group": {group: the same figures}},
//  "val_curve": [{"step", "occupancy_iou", "mean_iou"}],
//  "seconds": {"index", "train", "train_data_wait", "train_batch_build", "bn", "validation", "total"},
//  "samples_per_s",
//  "threads", "workers", "out", "encoder_weights_hash"}
// IoUs of classes absent from both prediction and labels are null.
nlohmann::json pretrain_bev(const PretrainBevOptions& options);

}  // namespace sensvla::lidar

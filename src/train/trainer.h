// The training loop of SPEC §6 (`sensvla train`): AdamW with the recipe's
// parameter groups, cosine schedule with warm-up, gradient accumulation and
// clipping, LoRA frozen for the first train.lora_freeze_share of the
// optimizer steps (the paper's 1 epoch of 30), BEV token dropout, an EMA of
// the trainable weights used for validation and `best/`, atomic checkpoints
// (RUN_DIR/step-N, last, best) that Policy::load reads directly, metrics as
// JSON lines with a loss-curve PNG, exact resume, and data-parallel ranks.
// Validation runs on the validation split only (best/ is chosen there); the
// test split is never read here. Every step's metrics line says whether
// LoRA trained in it ("lora": true/false), and the summary and every
// checkpoint's state.json give the steps LoRA trained.
//
// Determinism: every optimizer step reseeds torch's generator from
// (seed, step) before its forward passes (dropout, LoRA dropout, flow noise
// and times), and the loader's order and transforms derive from (seed,
// epoch, position). A resumed run therefore repeats exactly what the
// uninterrupted run would have done, on CPU with a fixed thread count.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "core/config.h"

namespace sensvla::train {

struct TrainOptions {
  Config config;
  std::string data_dir;
  std::string split_file;         // JSON {"train", "val", "test"}; "" = hash split (data.split_seed)
  std::string run_dir;
  std::string model = "sensvla";  // sensvla | baseline
  std::string vlm_dir;            // Hugging Face checkpoint (default config.vlm.checkpoint)
  std::string bev_encoder_dir;    // frozen PointPillars (sensvla)
  bool resume = false;
  int64_t max_steps = 0;          // 0: the config's epochs; on resume the run's own length is kept
  int64_t stop_after = 0;         // tests: leave the loop after this step, without a checkpoint,
                                  // as an interrupted run would (the schedule stays the full run's)
  int64_t val_every = 0;          // also validate every N optimizer steps (0: per epoch only)
  int64_t save_every = 0;         // also write step-N and last/ every N steps, without validating (0: only
                                  // where validation runs), so a killed run resumes from at most N steps back
  int64_t val_batches = 0;        // 0: the whole validation split
  int threads = 0;                // torch intra-op threads (0: leave)
  int workers = 2;                // loader threads
  int image_width = 0, image_height = 0;  // resize camera views in the loader (0: as recorded)
  double grad_clip = 1.0;
  std::string device = "auto";    // auto (CUDA when available) | cpu | cuda
  bool cache_encoders = true;     // frozen ViT + BEV outputs computed once per sample (encoder_cache.h)
  std::string cache_dir;          // "" = RUN_DIR/cache
  int64_t dump_gradients_step = 0;  // > 0: rank 0 writes that step's averaged gradients (before
                                    // clipping) to RUN_DIR/gradients-step-N.safetensors (checks, debugging)
  bool quiet = false;             // no progress bar
};

// Runs (or resumes) training; returns a summary
// {"steps", "epochs", "final_loss", "best_val_agg_z", "run_dir", "seconds", "samples_per_s", "device",
//  "autocast", "lora": {"frozen_steps", "trained_steps", "first_trained_step", "total_steps"},
//  "encoder_cache": {"dir", "hits", "misses", "bytes"} or null}. Steps count from 1: with frozen_steps = F,
// LoRA trains in steps F+1 .. total_steps (first_trained_step null when it never does).
nlohmann::json train(const TrainOptions& options);

}  // namespace sensvla::train

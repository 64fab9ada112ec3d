// Frozen-encoder caching for training (SPEC §3, §6): the vision tower's
// output (visual tokens + DeepStack features) and the PointPillars BEV map
// of a sample never change during a run — both encoders are frozen, and no
// training transform touches their inputs (images are only resized, points
// are not augmented) — so each is computed once per sample and read back
// in later epochs and validations.
//
// Entries live on disk, one safetensors file per sample and encoder:
//   <root>/vision/<key16>/<sha256(sample id)[:32]>.safetensors
//       "embeds" [M, Do], "deepstack.<k>" [M, Do] (model dtype), M = the
//       sample's merged visual tokens over both views
//   <root>/bev/<key16>/...  lidar::BevCache: "bev" [C_B, H, W] float32
// where the key is SHA-256 over the encoder's weights and everything else
// that shapes its output (image preprocessing, autocast dtype), and each
// entry's metadata repeats sample id and key in full (checked on read).
// The page cache keeps hot entries in memory; disk use is reported by
// bytes_on_disk().
//
// Exactness: an entry holds the very values the encoder produced for that
// sample in the batch where it was first seen, so a run reading them
// differs from one recomputing them only by the encoder's own batch-size
// rounding (float32: ~1e-7 relative).
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "lidar/bev_cache.h"
#include "policy/model.h"

namespace sensvla::train {

struct EncoderCacheOptions {
  std::string root;                 // cache directory (shared between runs is fine)
  int image_width = 0, image_height = 0;  // the loader's resize, part of the vision key
  bool autocast_bf16 = false;       // encoders run under bf16 autocast: part of both keys
};

class EncoderCache {
 public:
  EncoderCache(policy::PolicyModelImpl& model, const EncoderCacheOptions& options);

  // Fills input.vlm.vision (samples with views) and, for sensvla,
  // input.bev_map from the cache; misses are computed with the model's
  // frozen encoders (no grad), stored, and used. `sample_ids[i]` names
  // sample i of the batch. Points may be absent when every BEV is cached.
  void apply(policy::ModelInput& input, const std::vector<std::string>& sample_ids);

  // True when the BEV map of every id is cached (the loader may then skip the lidar).
  bool has_all_bev(const std::vector<std::string>& sample_ids) const;

  int64_t hits() const { return hits_; }
  int64_t misses() const { return misses_; }
  // Bytes of this run's entries (both encoders' key directories).
  int64_t bytes_on_disk() const;

 private:
  void apply_vision(policy::ModelInput& input, const std::vector<std::string>& ids);
  void apply_bev(policy::ModelInput& input, const std::vector<std::string>& ids);
  std::string vision_path(const std::string& id) const;

  policy::PolicyModelImpl& model_;
  EncoderCacheOptions options_;
  std::string vision_key_, bev_key_;
  std::unique_ptr<lidar::BevCache> bev_;
  int64_t hits_ = 0, misses_ = 0;
};

// "SEQUENCE@T0_NS": the sample id of eval::sample_id, used as cache key.
std::string cache_sample_id(const std::string& sequence, int64_t t0_ns);

}  // namespace sensvla::train

// Per-sample cache of a frozen encoder's BEV maps, so training does not run
// the encoder again every epoch (SPEC §3: keyed by sample and encoder
// weights hash).
//
// Layout: <root>/<first 16 hex digits of the weights hash>/<first 32 hex
// digits of SHA-256(sample id)>.safetensors, one tensor "bev" [C_B, H, W]
// float32, with metadata sample_id and encoder_hash (both in full) checked
// on every read, so neither a hash-prefix collision nor an encoder change
// can hand back a stale map. Entries are written atomically.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <optional>
#include <string>

#include "lidar/encoder.h"

namespace sensvla::lidar {

class BevCache {
 public:
  // `shape` is the encoder's; every entry read must have it.
  BevCache(std::string root, std::string encoder_hash, const BevShape& shape);

  // B [C_B, H, W] float32 on the CPU, or none when absent. A file that
  // exists but is not a valid entry for this sample and encoder (corrupt,
  // wrong shape, other sample or encoder) is a BadInput naming it.
  std::optional<torch::Tensor> get(const std::string& sample_id) const;
  // bev [C_B, H, W] (any device).
  void put(const std::string& sample_id, const torch::Tensor& bev) const;

  // The maps of a batch: cached ones are read, the others computed with
  // `encode` (called once with the missing indices' positions, returning
  // [k, C_B, H, W]) and stored. -> [b, C_B, H, W] on the CPU.
  template <class Encode>
  torch::Tensor get_or_compute(const std::vector<std::string>& sample_ids, Encode&& encode);

  std::string path_of(const std::string& sample_id) const;
  int64_t hits() const { return hits_; }
  int64_t misses() const { return misses_; }

 private:
  torch::Tensor assemble(const std::vector<std::string>& ids, std::vector<std::optional<torch::Tensor>>& found,
                         const std::vector<int64_t>& missing, const torch::Tensor& computed);

  std::string root_;
  std::string hash_;
  BevShape shape_;
  int64_t hits_ = 0;
  int64_t misses_ = 0;
};

template <class Encode>
torch::Tensor BevCache::get_or_compute(const std::vector<std::string>& sample_ids, Encode&& encode) {
  std::vector<std::optional<torch::Tensor>> found;
  std::vector<int64_t> missing;
  for (size_t i = 0; i < sample_ids.size(); ++i) {
    found.push_back(get(sample_ids[i]));
    if (!found.back()) missing.push_back(static_cast<int64_t>(i));
  }
  hits_ += static_cast<int64_t>(sample_ids.size() - missing.size());
  misses_ += static_cast<int64_t>(missing.size());
  torch::Tensor computed;
  if (!missing.empty()) computed = encode(missing);
  return assemble(sample_ids, found, missing, computed);
}

}  // namespace sensvla::lidar

// Frozen-encoder BEV map cache (see bev_cache.h).
#include "lidar/bev_cache.h"

#include <torch/torch.h>

#include <filesystem>

#include "core/error.h"
#include "core/safetensors.h"
#include "core/sha256.h"

namespace sensvla::lidar {

BevCache::BevCache(std::string root, std::string encoder_hash, const BevShape& shape)
    : root_(std::move(root)), hash_(std::move(encoder_hash)), shape_(shape) {
  if (hash_.size() < 16) throw_internal("BevCache: encoder hash '" + hash_ + "' is too short");
}

std::string BevCache::path_of(const std::string& sample_id) const {
  std::string id_hash = sha256_hex(sample_id.data(), sample_id.size());
  return root_ + "/" + hash_.substr(0, 16) + "/" + id_hash.substr(0, 32) + ".safetensors";
}

std::optional<torch::Tensor> BevCache::get(const std::string& sample_id) const {
  std::string path = path_of(sample_id);
  if (!std::filesystem::exists(path)) return std::nullopt;
  auto file = SafetensorsFile::open(path);  // BadInput naming the file when corrupt
  auto meta = file->metadata();
  auto field = [&](const char* key) {
    auto it = meta.find(key);
    return it == meta.end() ? std::string() : it->second;
  };
  if (field("sample_id") != sample_id || field("encoder_hash") != hash_) {
    throw_bad_input(path + ": cache entry is for sample '" + field("sample_id") + "' / encoder " +
                    field("encoder_hash").substr(0, 16) + ", expected '" + sample_id + "' / " + hash_.substr(0, 16) +
                    " (remove the file)");
  }
  auto bev = file->tensor("bev");
  std::vector<int64_t> expected = {shape_.channels, shape_.height, shape_.width};
  if (bev.sizes() != c10::IntArrayRef(expected) || bev.scalar_type() != torch::kFloat32) {
    throw_bad_input(path + ": tensor 'bev': expected float32 " + c10::str(c10::IntArrayRef(expected)) + ", found " +
                    c10::toString(bev.scalar_type()) + " " + c10::str(bev.sizes()));
  }
  return bev;
}

void BevCache::put(const std::string& sample_id, const torch::Tensor& bev) const {
  std::vector<int64_t> expected = {shape_.channels, shape_.height, shape_.width};
  TORCH_CHECK(bev.sizes() == c10::IntArrayRef(expected), "BevCache::put: expected ", c10::IntArrayRef(expected),
              ", got ", bev.sizes());
  std::string path = path_of(sample_id);
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  save_safetensors(path, {{"bev", bev.detach().to(torch::kCPU, torch::kFloat32).contiguous()}},
                   {{"sample_id", sample_id}, {"encoder_hash", hash_}});
}

torch::Tensor BevCache::assemble(const std::vector<std::string>& ids, std::vector<std::optional<torch::Tensor>>& found,
                                 const std::vector<int64_t>& missing, const torch::Tensor& computed) {
  if (!missing.empty()) {
    TORCH_CHECK(computed.dim() == 4 && computed.size(0) == static_cast<int64_t>(missing.size()),
                "BevCache: encode returned ", computed.sizes(), " for ", missing.size(), " samples");
    auto cpu = computed.detach().to(torch::kCPU, torch::kFloat32);
    for (size_t j = 0; j < missing.size(); ++j) {
      put(ids[missing[j]], cpu[j]);
      found[missing[j]] = cpu[j];
    }
  }
  std::vector<torch::Tensor> maps;
  for (auto& f : found) maps.push_back(*f);
  return torch::stack(maps);
}

}  // namespace sensvla::lidar

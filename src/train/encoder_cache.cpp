// Frozen-encoder cache (see encoder_cache.h).
#include "train/encoder_cache.h"

#include <filesystem>
#include <optional>

#include <torch/torch.h>

#include "core/error.h"
#include "core/safetensors.h"
#include "core/sha256.h"
#include "lidar/encoder_io.h"

namespace sensvla::train {
namespace fs = std::filesystem;

namespace {

void hash_tensor(Sha256& sha, const std::string& name, const torch::Tensor& t) {
  auto cpu = t.detach().to(torch::kCPU).contiguous();
  std::string head = name + c10::str(cpu.sizes()) + c10::toString(cpu.scalar_type());
  sha.update(head.data(), head.size() + 1);  // with its NUL as a separator
  sha.update(cpu.data_ptr(), static_cast<size_t>(cpu.numel()) * cpu.element_size());
}

// Views of one prompt: the maximal runs of the image token.
int64_t views_in(const std::vector<int64_t>& ids, int64_t image_token) {
  int64_t n = 0;
  for (size_t j = 0; j < ids.size(); ++j)
    if (ids[j] == image_token && (j == 0 || ids[j - 1] != image_token)) ++n;
  return n;
}

int64_t dir_bytes(const fs::path& dir) {
  int64_t total = 0;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return 0;
  for (const auto& e : fs::recursive_directory_iterator(dir, ec))
    if (e.is_regular_file(ec)) total += static_cast<int64_t>(e.file_size(ec));
  return total;
}

}  // namespace

std::string cache_sample_id(const std::string& sequence, int64_t t0_ns) { return sequence + "@" + std::to_string(t0_ns); }

EncoderCache::EncoderCache(policy::PolicyModelImpl& model, const EncoderCacheOptions& options)
    : model_(model), options_(options) {
  if (options_.root.empty()) throw_internal("EncoderCache: no root directory");
  const std::string precision = options_.autocast_bf16 ? "autocast-bf16" : "float";
  {
    Sha256 sha;
    for (const auto& p : model_.vlm->visual->named_parameters(true)) hash_tensor(sha, p.key(), p.value());
    for (const auto& b : model_.vlm->visual->named_buffers(true)) hash_tensor(sha, b.key(), b.value());
    std::string settings = "image " + std::to_string(options_.image_width) + "x" + std::to_string(options_.image_height) +
                           " max_pixels " + std::to_string(model_.config.vlm.image_max_pixels) + " " + precision;
    sha.update(settings.data(), settings.size());
    vision_key_ = sha.hex_digest();
  }
  if (model_.kind == policy::ModelKind::SensVLA) {
    std::string text = lidar::encoder_weights_hash(*model_.bev_encoder) + " " + precision;
    bev_key_ = sha256_hex(text.data(), text.size());
    bev_ = std::make_unique<lidar::BevCache>(options_.root + "/bev", bev_key_, lidar::bev_shape(model_.config.lidar));
  }
}

std::string EncoderCache::vision_path(const std::string& id) const {
  return options_.root + "/vision/" + vision_key_.substr(0, 16) + "/" + sha256_hex(id.data(), id.size()).substr(0, 32) +
         ".safetensors";
}

void EncoderCache::apply(policy::ModelInput& input, const std::vector<std::string>& sample_ids) {
  if (static_cast<int64_t>(sample_ids.size()) != input.batch())
    throw_internal("EncoderCache::apply: " + std::to_string(sample_ids.size()) + " ids for a batch of " +
                   std::to_string(input.batch()));
  torch::NoGradGuard frozen;
  apply_vision(input, sample_ids);
  if (bev_) apply_bev(input, sample_ids);
}

void EncoderCache::apply_vision(policy::ModelInput& input, const std::vector<std::string>& ids) {
  auto& vin = input.vlm;
  if (vin.grids.empty()) return;  // no sample has views
  const auto& vc = model_.vlm->config;
  const int64_t unit = vc.vision.merge_unit();
  const int64_t taps = static_cast<int64_t>(vc.vision.deepstack_visual_indexes.size());

  struct Entry {
    int64_t first_grid = 0, grids = 0, first_row = 0, rows = 0, tokens = 0;
    std::vector<torch::Tensor> parts;  // embeds, then one per DeepStack tap
  };
  std::vector<Entry> entries(ids.size());
  std::vector<size_t> missing;
  int64_t grid = 0, row = 0;
  for (size_t i = 0; i < ids.size(); ++i) {
    Entry& e = entries[i];
    e.first_grid = grid;
    e.first_row = row;
    e.grids = views_in(vin.ids[i], vc.image_token_id);
    for (int64_t g = grid; g < grid + e.grids; ++g) {
      const auto& gr = vin.grids.at(static_cast<size_t>(g));
      e.rows += gr[0] * gr[1] * gr[2];
    }
    e.tokens = e.rows / unit;
    grid += e.grids;
    row += e.rows;
    if (e.grids == 0) continue;
    const std::string path = vision_path(ids[i]);
    if (!fs::exists(path)) {
      missing.push_back(i);
      continue;
    }
    auto file = SafetensorsFile::open(path);  // BadInput naming the file when corrupt
    const auto& meta = file->metadata();
    auto field = [&](const char* key) {
      auto it = meta.find(key);
      return it == meta.end() ? std::string() : it->second;
    };
    if (field("sample_id") != ids[i] || field("encoder_key") != vision_key_)
      throw_bad_input(path + ": cache entry is for sample '" + field("sample_id") + "', expected '" + ids[i] +
                      "' (remove the file)");
    for (int64_t k = -1; k < taps; ++k) {
      const std::string name = k < 0 ? "embeds" : "deepstack." + std::to_string(k);
      if (!file->contains(name)) throw_bad_input(path + ": cache entry lacks tensor '" + name + "' (remove the file)");
      auto t = file->tensor(name);
      if (t.dim() != 2 || t.size(0) != e.tokens || t.size(1) != vc.vision.out_hidden_size)
        throw_bad_input(path + ": tensor '" + name + "': expected [" + std::to_string(e.tokens) + ", " +
                        std::to_string(vc.vision.out_hidden_size) + "], found " + c10::str(t.sizes()) +
                        " (remove the file)");
      e.parts.push_back(t.clone());
    }
    ++hits_;
  }
  if (grid != static_cast<int64_t>(vin.grids.size()))
    throw_internal("EncoderCache: prompts hold " + std::to_string(grid) + " views, the input " +
                   std::to_string(vin.grids.size()) + " grids");

  if (!missing.empty()) {
    std::vector<torch::Tensor> pixels;
    std::vector<vlm::Grid> grids;
    for (size_t i : missing) {
      const Entry& e = entries[i];
      pixels.push_back(vin.pixel_values.narrow(0, e.first_row, e.rows));
      grids.insert(grids.end(), vin.grids.begin() + e.first_grid, vin.grids.begin() + e.first_grid + e.grids);
    }
    vlm::VisionOutput out = model_.vlm->visual(torch::cat(pixels), grids);
    int64_t at = 0;
    for (size_t i : missing) {
      Entry& e = entries[i];
      std::vector<NamedTensor> tensors;
      e.parts.push_back(out.embeds.narrow(0, at, e.tokens).detach().to(torch::kCPU));
      tensors.push_back({"embeds", e.parts.back()});
      for (size_t k = 0; k < out.deepstack.size(); ++k) {
        e.parts.push_back(out.deepstack[k].narrow(0, at, e.tokens).detach().to(torch::kCPU));
        tensors.push_back({"deepstack." + std::to_string(k), e.parts.back()});
      }
      at += e.tokens;
      const std::string path = vision_path(ids[i]);
      fs::create_directories(fs::path(path).parent_path());
      save_safetensors(path, tensors, {{"sample_id", ids[i]}, {"encoder_key", vision_key_}});
      ++misses_;
    }
  }

  vlm::VisionOutput vision;
  std::vector<std::vector<torch::Tensor>> columns(static_cast<size_t>(taps + 1));
  for (const Entry& e : entries)
    for (size_t k = 0; k < e.parts.size(); ++k) columns[k].push_back(e.parts[k]);
  const auto device = model_.device();
  vision.embeds = torch::cat(columns[0]).to(device);
  for (int64_t k = 0; k < taps; ++k) vision.deepstack.push_back(torch::cat(columns[static_cast<size_t>(k + 1)]).to(device));
  vin.vision = std::move(vision);
}

void EncoderCache::apply_bev(policy::ModelInput& input, const std::vector<std::string>& ids) {
  const auto device = model_.device();
  const int64_t before = bev_->misses();
  input.bev_map = bev_->get_or_compute(ids, [&](const std::vector<int64_t>& missing) {
    if (!input.points.defined())
      throw_internal("EncoderCache: BEV maps of " + std::to_string(missing.size()) + " samples missing and no points");
    auto points = input.points.to(device, torch::kFloat32);
    auto batch = input.point_batch.defined()
                     ? input.point_batch.to(device)
                     : torch::zeros({points.size(0)}, torch::TensorOptions(device).dtype(torch::kInt64));
    // Renumber the missing samples 0..k-1; every other point is dropped.
    auto remap = torch::full({input.batch()}, -1, torch::TensorOptions(device).dtype(torch::kInt64));
    remap.index_put_({torch::tensor(missing, torch::kInt64).to(device)},
                     torch::arange(static_cast<int64_t>(missing.size()), torch::TensorOptions(device).dtype(torch::kInt64)));
    auto new_batch = remap.index_select(0, batch);
    auto keep = new_batch >= 0;
    auto pillars = model_.pillariser->run(points.index({keep}), new_batch.index({keep}),
                                          static_cast<int64_t>(missing.size()));
    return model_.bev_encoder(pillars);
  });
  hits_ += static_cast<int64_t>(ids.size()) - (bev_->misses() - before);
  misses_ += bev_->misses() - before;
}

bool EncoderCache::has_all_bev(const std::vector<std::string>& sample_ids) const {
  if (!bev_) return true;
  for (const auto& id : sample_ids)
    if (!fs::exists(bev_->path_of(id))) return false;
  return true;
}

int64_t EncoderCache::bytes_on_disk() const {
  int64_t total = dir_bytes(options_.root + "/vision/" + vision_key_.substr(0, 16));
  if (bev_) total += dir_bytes(options_.root + "/bev/" + bev_key_.substr(0, 16));
  return total;
}

}  // namespace sensvla::train

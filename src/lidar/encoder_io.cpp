// Encoder weight table, strict loading, saving and hashing (encoder_io.h).
// Shapes come from the config, so a file that disagrees with its own
// config.json is caught at load, not in the first forward.
#include "lidar/encoder_io.h"

#include <torch/torch.h>

#include <filesystem>
#include <map>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/safetensors.h"
#include "core/sha256.h"

namespace sensvla::lidar {
namespace {

void add_norm(std::vector<EncoderWeight>& t, const std::string& prefix, int64_t channels) {
  for (const char* name : {"weight", "bias", "running_mean", "running_var"}) t.push_back({prefix + name, {channels}});
  t.push_back({prefix + "num_batches_tracked", {}, /*optional=*/true});
}

std::string shape_text(c10::IntArrayRef shape) { return c10::str(shape); }

// Parameters and buffers of the module by their registered (= table) names.
std::map<std::string, torch::Tensor> module_tensors(const torch::nn::Module& module) {
  std::map<std::string, torch::Tensor> all;
  for (const auto& item : module.named_parameters(true)) all[item.key()] = item.value();
  for (const auto& item : module.named_buffers(true)) all[item.key()] = item.value();
  return all;
}

// The module's tensors in table order; an internal error if the two disagree.
std::vector<std::pair<EncoderWeight, torch::Tensor>> table_tensors(const PointPillarsEncoderImpl& encoder) {
  auto table = encoder_weight_table(encoder.config());
  auto tensors = module_tensors(encoder);
  std::vector<std::pair<EncoderWeight, torch::Tensor>> out;
  for (const auto& entry : table) {
    auto it = tensors.find(entry.name);
    if (it == tensors.end()) throw_internal("encoder weight table names '" + entry.name + "', the module has none");
    out.push_back({entry, it->second});
    tensors.erase(it);
  }
  if (!tensors.empty()) throw_internal("encoder module tensor '" + tensors.begin()->first + "' is not in the table");
  return out;
}

}  // namespace

std::vector<EncoderWeight> encoder_weight_table(const LidarConfig& c) {
  std::vector<EncoderWeight> t;
  t.push_back({"vfe.pfn_layers.0.linear.weight", {c.pfn_channels, kPillarFeatures}});
  add_norm(t, "vfe.pfn_layers.0.norm.", c.pfn_channels);
  int64_t in = c.pfn_channels;
  for (size_t i = 0; i < c.layer_nums.size(); ++i) {
    std::string block = "backbone_2d.blocks." + std::to_string(i) + ".";
    int64_t out = c.num_filters[i];
    // Sequential indices: 0 ZeroPad2d, then (Conv, BN, ReLU) triples from 1.
    for (int64_t l = 0; l <= c.layer_nums[i]; ++l) {
      t.push_back({block + std::to_string(1 + 3 * l) + ".weight", {out, l == 0 ? in : out, 3, 3}});
      add_norm(t, block + std::to_string(2 + 3 * l) + ".", out);
    }
    in = out;
  }
  for (size_t i = 0; i < c.layer_nums.size(); ++i) {
    std::string deblock = "backbone_2d.deblocks." + std::to_string(i) + ".";
    int64_t u = c.upsample_strides[i];
    // ConvTranspose2d weights are [in, out, k, k].
    t.push_back({deblock + "0.weight", {c.num_filters[i], c.upsample_filters[i], u, u}});
    add_norm(t, deblock + "1.", c.upsample_filters[i]);
  }
  return t;
}

EncoderLoadReport load_encoder_weights(PointPillarsEncoderImpl& encoder, const std::string& path) {
  auto file = SafetensorsFile::open(path);
  EncoderLoadReport report;
  std::set<std::string> used;
  torch::NoGradGuard no_grad;
  for (auto& [entry, target] : table_tensors(encoder)) {
    if (!file->contains(entry.name)) {
      if (entry.optional) {
        report.absent_optional.push_back(entry.name);
        continue;
      }
      throw_bad_input(path + ": tensor '" + entry.name + "': missing (expected shape " +
                      shape_text(entry.shape) + ")");
    }
    auto source = file->tensor(entry.name);
    if (source.sizes() != c10::IntArrayRef(entry.shape)) {
      throw_bad_input(path + ": tensor '" + entry.name + "': expected shape " + shape_text(entry.shape) +
                      ", found " + shape_text(source.sizes()));
    }
    bool integral = target.scalar_type() == torch::kInt64;
    if (integral ? source.is_floating_point() : !source.is_floating_point()) {
      throw_bad_input(path + ": tensor '" + entry.name + "': expected " + (integral ? "an integer" : "a float") +
                      " dtype, found " + c10::toString(source.scalar_type()));
    }
    target.copy_(source.to(target.scalar_type()));
    used.insert(entry.name);
    ++report.tensors;
  }
  for (const auto& name : file->names()) {
    if (!used.count(name)) report.unused.push_back(name);
  }
  return report;
}

void save_encoder(const PointPillarsEncoderImpl& encoder, const Config& config, const std::string& dir) {
  Config expected = config;
  expected.lidar = encoder.config();
  const std::string diff = config_difference(config, expected, "config", "encoder");
  if (!diff.empty()) throw_internal("save_encoder: the config's lidar section is not the encoder's (" + diff + ")");
  std::filesystem::create_directories(dir);
  std::vector<NamedTensor> tensors;
  for (const auto& [entry, tensor] : table_tensors(encoder)) {
    tensors.push_back({entry.name, tensor.detach().to(torch::kCPU).contiguous()});
  }
  save_safetensors(dir + "/encoder.safetensors", tensors, {{"format", "sensvla-pointpillars"}});
  write_file_atomic(dir + "/config.json", config_to_json(config) + "\n");
}

LoadedEncoder load_encoder(const std::string& dir, bool frozen) {
  LoadedEncoder out;
  out.config = config_from_json(read_file(dir + "/config.json"), dir + "/config.json");
  out.encoder = PointPillarsEncoder(out.config.lidar);
  out.report = load_encoder_weights(*out.encoder, dir + "/encoder.safetensors");
  if (frozen) out.encoder->freeze();
  out.weights_hash = encoder_weights_hash(*out.encoder);
  return out;
}

std::string encoder_weights_hash(const PointPillarsEncoderImpl& encoder) {
  Sha256 sha;
  for (const auto& [entry, tensor] : table_tensors(encoder)) {
    auto cpu = tensor.detach().to(torch::kCPU).contiguous();
    if (cpu.is_floating_point()) cpu = cpu.to(torch::kFloat32);
    std::string head = entry.name + shape_text(cpu.sizes()) + c10::toString(cpu.scalar_type());
    sha.update(head.data(), head.size() + 1);  // with its terminating NUL as a separator
    sha.update(cpu.data_ptr(), cpu.numel() * cpu.element_size());
  }
  return sha.hex_digest();
}

}  // namespace sensvla::lidar

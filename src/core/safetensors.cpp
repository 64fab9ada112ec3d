// safetensors reader/writer over torch; see safetensors.h.
#include "core/safetensors.h"

#include <sys/stat.h>

#include <algorithm>
#include <cstring>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace sensvla {
namespace {

bool is_directory(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

bool is_file(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

std::string dir_of(const std::string& path) {
  auto slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

torch::ScalarType to_scalar_type(DType dtype) {
  switch (dtype) {
    case DType::F64: return torch::kFloat64;
    case DType::F32: return torch::kFloat32;
    case DType::F16: return torch::kFloat16;
    case DType::BF16: return torch::kBFloat16;
    case DType::I64: return torch::kInt64;
    case DType::I32: return torch::kInt32;
    case DType::I16: return torch::kInt16;
    case DType::I8: return torch::kInt8;
    case DType::U8: return torch::kUInt8;
    case DType::BOOL: return torch::kBool;
  }
  throw_internal("unhandled safetensors dtype");
}

DType from_scalar_type(torch::ScalarType type) {
  switch (type) {
    case torch::kFloat64: return DType::F64;
    case torch::kFloat32: return DType::F32;
    case torch::kFloat16: return DType::F16;
    case torch::kBFloat16: return DType::BF16;
    case torch::kInt64: return DType::I64;
    case torch::kInt32: return DType::I32;
    case torch::kInt16: return DType::I16;
    case torch::kInt8: return DType::I8;
    case torch::kUInt8: return DType::U8;
    case torch::kBool: return DType::BOOL;
    default: break;
  }
  throw_bad_input(std::string("tensor dtype ") + c10::toString(type) + " cannot be stored in safetensors");
}

// ---------------------------------------------------------------- SafetensorsFile

std::shared_ptr<SafetensorsFile> SafetensorsFile::open(const std::string& path) {
  auto file = MappedFile::open(path);
  auto header = parse_safetensors_header(file->data(), file->size(), path);
  return std::shared_ptr<SafetensorsFile>(new SafetensorsFile(std::move(file), std::move(header)));
}

std::vector<std::string> SafetensorsFile::names() const {
  std::vector<std::string> out;
  for (const auto& t : header_.tensors) out.push_back(t.name);
  return out;
}

torch::Tensor SafetensorsFile::tensor(const std::string& name) const {
  const TensorInfo* info = header_.find(name);
  if (info == nullptr) throw_bad_input(path() + ": no tensor named '" + name + "'");
  auto options = torch::TensorOptions().dtype(to_scalar_type(info->dtype));
  if (info->nbytes() == 0) return torch::empty(info->shape, options);
  uint8_t* p = file_->data() + header_.data_offset + info->begin;
  if (reinterpret_cast<uintptr_t>(p) % dtype_size(info->dtype) != 0) {
    // Writers that do not align tensors: copy rather than hand out a view
    // that some kernels would read misaligned.
    auto out = torch::empty(info->shape, options);
    std::memcpy(out.data_ptr(), p, info->nbytes());
    return out;
  }
  std::shared_ptr<MappedFile> keep = file_;
  return torch::from_blob(p, info->shape, [keep](void*) mutable { keep.reset(); }, options);
}

// ---------------------------------------------------------------- Checkpoint

Checkpoint Checkpoint::open(const std::string& path) {
  Checkpoint ckpt;
  ckpt.root_ = path;
  std::string index;
  std::string single;
  if (is_directory(path)) {
    if (is_file(path + "/model.safetensors.index.json")) {
      index = path + "/model.safetensors.index.json";
    } else if (is_file(path + "/model.safetensors")) {
      single = path + "/model.safetensors";
    } else {
      throw_bad_input(path + ": directory holds neither model.safetensors nor model.safetensors.index.json");
    }
  } else if (ends_with(path, ".json")) {
    index = path;
  } else {
    single = path;
  }

  if (!single.empty()) {
    auto file = SafetensorsFile::open(single);
    for (const auto& t : file->header().tensors) ckpt.shard_of_[t.name] = single;
    ckpt.opened_[single] = file;
    return ckpt;
  }

  ckpt.index_path_ = index;
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(read_file(index));
  } catch (const nlohmann::json::parse_error& e) {
    throw_bad_input(index + ": invalid JSON at byte " + std::to_string(e.byte) + ": expected a safetensors index");
  }
  auto map = doc.find("weight_map");
  if (!doc.is_object() || map == doc.end() || !map->is_object()) {
    throw_bad_input(index + ": key 'weight_map': expected an object mapping tensor names to shard files");
  }
  std::string dir = dir_of(index);
  for (const auto& [name, shard] : map->items()) {
    if (!shard.is_string()) {
      throw_bad_input(index + ": weight_map['" + name + "']: expected a file name, found " + shard.dump());
    }
    std::string file = shard.get<std::string>();
    if (file.empty() || file.find('/') != std::string::npos) {
      throw_bad_input(index + ": weight_map['" + name + "']: shard '" + file + "' must be a file name in the same directory");
    }
    ckpt.shard_of_[name] = dir + "/" + file;
  }
  return ckpt;
}

std::vector<std::string> Checkpoint::names() const {
  std::vector<std::string> out;
  for (const auto& [name, unused] : shard_of_) {
    (void)unused;
    out.push_back(name);
  }
  return out;
}

std::vector<std::string> Checkpoint::files() const {
  std::vector<std::string> out;
  for (const auto& [unused, file] : shard_of_) {
    (void)unused;
    if (std::find(out.begin(), out.end(), file) == out.end()) out.push_back(file);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::shared_ptr<SafetensorsFile> Checkpoint::file_of(const std::string& name) const {
  auto it = shard_of_.find(name);
  if (it == shard_of_.end()) throw_bad_input(root_ + ": no tensor named '" + name + "'");
  auto opened = opened_.find(it->second);
  if (opened != opened_.end()) return opened->second;
  if (!is_file(it->second)) {
    throw_bad_input(index_path_ + ": shard '" + it->second + "' (holding '" + name + "') does not exist");
  }
  auto file = SafetensorsFile::open(it->second);
  // Every tensor the index places in this shard must really be there.
  for (const auto& [tensor, shard] : shard_of_) {
    if (shard == it->second && !file->contains(tensor)) {
      throw_bad_input(it->second + ": index " + index_path_ + " places tensor '" + tensor +
                      "' here but the shard does not hold it");
    }
  }
  opened_[it->second] = file;
  return file;
}

const TensorInfo& Checkpoint::info(const std::string& name) const { return *file_of(name)->header().find(name); }

torch::Tensor Checkpoint::tensor(const std::string& name) const { return file_of(name)->tensor(name); }

std::optional<torch::Tensor> Checkpoint::maybe_tensor(const std::string& name) const {
  if (!contains(name)) return std::nullopt;
  return tensor(name);
}

// ---------------------------------------------------------------- writer

void save_safetensors(const std::string& path, const std::vector<NamedTensor>& tensors,
                      const std::map<std::string, std::string>& metadata) {
  std::vector<size_t> order(tensors.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::vector<torch::Tensor> cpu(tensors.size());
  for (size_t i = 0; i < tensors.size(); ++i) {
    if (!tensors[i].tensor.defined()) throw_internal(path + ": tensor '" + tensors[i].name + "' is undefined");
    cpu[i] = tensors[i].tensor.detach().to(torch::kCPU).contiguous();
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return cpu[a].element_size() > cpu[b].element_size();
  });

  nlohmann::json header = nlohmann::json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  uint64_t offset = 0;
  for (size_t i : order) {
    const std::string& name = tensors[i].name;
    if (name == "__metadata__" || header.contains(name)) {
      throw_internal(path + ": tensor name '" + name + "' is reserved or used twice");
    }
    uint64_t nbytes = static_cast<uint64_t>(cpu[i].numel()) * cpu[i].element_size();
    header[name] = {{"dtype", dtype_name(from_scalar_type(cpu[i].scalar_type()))},
                    {"shape", cpu[i].sizes().vec()},
                    {"data_offsets", {offset, offset + nbytes}}};
    offset += nbytes;
  }
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // data section starts 8-aligned

  AtomicFile out(path);
  uint8_t length[8];
  for (int i = 0; i < 8; ++i) length[i] = static_cast<uint8_t>(static_cast<uint64_t>(text.size()) >> (8 * i));
  out.write(length, sizeof length);
  out.write(text.data(), text.size());
  for (size_t i : order) {
    out.write(cpu[i].data_ptr(), static_cast<size_t>(cpu[i].numel()) * cpu[i].element_size());
  }
  out.commit();
}

}  // namespace sensvla

// safetensors checkpoints as torch tensors: a memory-mapped reader handing out
// zero-copy views, sharded checkpoints through model.safetensors.index.json,
// and an atomic writer.
//
// Tensors returned by the reader alias the mapping (MAP_PRIVATE: writing to
// them never changes the file) and keep it alive. Only pages of tensors that
// are asked for and used are ever read from disk.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <torch/types.h>

#include "core/mapped_file.h"
#include "core/safetensors_header.h"

namespace sensvla {

torch::ScalarType to_scalar_type(DType dtype);
DType from_scalar_type(torch::ScalarType type);  // BadInput for unsupported types

// One .safetensors file.
class SafetensorsFile {
 public:
  static std::shared_ptr<SafetensorsFile> open(const std::string& path);

  const std::string& path() const { return file_->path(); }
  const SafetensorsHeader& header() const { return header_; }
  const std::map<std::string, std::string>& metadata() const { return header_.metadata; }
  bool contains(const std::string& name) const { return header_.find(name) != nullptr; }
  std::vector<std::string> names() const;

  // Zero-copy view (copied only if the bytes are misaligned for the dtype).
  // Throws BadInput naming the file and tensor when it is absent.
  torch::Tensor tensor(const std::string& name) const;
  // Raw bytes of a tensor inside the mapping.
  const uint8_t* bytes(const TensorInfo& info) const { return file_->data() + header_.data_offset + info.begin; }
  const MappedFile& mapping() const { return *file_; }

 private:
  SafetensorsFile(std::shared_ptr<MappedFile> file, SafetensorsHeader header)
      : file_(std::move(file)), header_(std::move(header)) {}
  std::shared_ptr<MappedFile> file_;
  SafetensorsHeader header_;
};

// A Hugging Face style checkpoint: a single .safetensors file, a directory
// holding model.safetensors, or a directory (or index path) with
// model.safetensors.index.json naming shards. Shards are opened lazily, so a
// consumer that asks for a subset never opens (or pages in) the others.
class Checkpoint {
 public:
  static Checkpoint open(const std::string& path);

  const std::string& root() const { return root_; }
  bool sharded() const { return !index_path_.empty(); }
  bool contains(const std::string& name) const { return shard_of_.count(name) > 0; }
  std::vector<std::string> names() const;  // sorted
  // Files that make up the checkpoint (one, or every shard).
  std::vector<std::string> files() const;

  torch::Tensor tensor(const std::string& name) const;
  std::optional<torch::Tensor> maybe_tensor(const std::string& name) const;
  // Header entry of a tensor (opens its shard).
  const TensorInfo& info(const std::string& name) const;
  std::shared_ptr<SafetensorsFile> file_of(const std::string& name) const;
  // Number of shard files opened so far.
  size_t opened_files() const { return opened_.size(); }

 private:
  std::string root_;
  std::string index_path_;
  std::map<std::string, std::string> shard_of_;  // tensor name -> file path
  mutable std::map<std::string, std::shared_ptr<SafetensorsFile>> opened_;
};

struct NamedTensor {
  std::string name;
  torch::Tensor tensor;
};

// Writes `tensors` (any device, any layout; copied to contiguous CPU) with
// `metadata` into `path` atomically: a temporary file in the same directory,
// fsync, rename. On any failure the temporary is removed and `path` untouched.
// Tensors are laid out by element size, largest first, so every tensor is
// aligned for its dtype when the data section is (the header is padded to 8).
void save_safetensors(const std::string& path, const std::vector<NamedTensor>& tensors,
                      const std::map<std::string, std::string>& metadata = {});

}  // namespace sensvla

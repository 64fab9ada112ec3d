// safetensors container format: parsing and validation of the header, with
// no dependency on torch (the fuzz target and `weights inspect` use it alone).
//
// Layout: u64 little-endian N | N bytes of UTF-8 JSON | data section.
// JSON: {"<name>": {"dtype": "F32", "shape": [..], "data_offsets": [b, e]},
//        "__metadata__": {"<key>": "<string>"}}; offsets are relative to the
// start of the data section.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace sensvla {

enum class DType { F64, F32, F16, BF16, I64, I32, I16, I8, U8, BOOL };

const char* dtype_name(DType dtype);
size_t dtype_size(DType dtype);
// Returns false for a name the format does not define (or we do not support).
bool parse_dtype(const std::string& name, DType* out);

struct TensorInfo {
  std::string name;
  DType dtype = DType::F32;
  std::vector<int64_t> shape;
  uint64_t begin = 0;  // byte offsets relative to the data section
  uint64_t end = 0;
  uint64_t numel() const;
  uint64_t nbytes() const { return end - begin; }
};

struct SafetensorsHeader {
  std::vector<TensorInfo> tensors;  // in data-offset order
  std::map<std::string, std::string> metadata;
  uint64_t header_size = 0;  // N
  uint64_t data_offset = 0;  // 8 + N: where the data section starts in the file
  uint64_t data_size = 0;
  const TensorInfo* find(const std::string& name) const;
};

// Headers larger than this are rejected before any JSON is parsed (the
// reference implementation uses the same 100 MB bound).
constexpr uint64_t kMaxSafetensorsHeader = 100'000'000;

// Parses and validates the first `size` bytes of a file named `file` (used
// only in messages). Every violation throws a one-line BadInput error naming
// the file, the tensor and the expected versus found value.
SafetensorsHeader parse_safetensors_header(const uint8_t* data, size_t size, const std::string& file);

}  // namespace sensvla

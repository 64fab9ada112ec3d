// Strict safetensors header validation. Rules, in the order checked:
//   1. at least 8 bytes; N <= kMaxSafetensorsHeader; 8 + N <= file size
//   2. header is well-formed UTF-8 JSON, a top-level object, no duplicate keys
//   3. each entry: known dtype, shape of non-negative integers, data_offsets
//      [begin, end] with begin <= end
//   4. dtype size x product(shape) == end - begin (overflow-checked)
//   5. offsets lie inside the data section, and sorted by begin they tile it
//      exactly: no gap, no overlap, no trailing bytes
//   6. __metadata__, when present, maps strings to strings
#include "core/safetensors_header.h"

#include <algorithm>
#include <cstring>
#include <set>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace sensvla {
namespace {

using nlohmann::json;

struct DTypeEntry {
  DType dtype;
  const char* name;
  size_t size;
};
constexpr DTypeEntry kDTypes[] = {
    {DType::F64, "F64", 8}, {DType::F32, "F32", 4}, {DType::F16, "F16", 2},
    {DType::BF16, "BF16", 2}, {DType::I64, "I64", 8}, {DType::I32, "I32", 4},
    {DType::I16, "I16", 2}, {DType::I8, "I8", 1}, {DType::U8, "U8", 1},
    {DType::BOOL, "BOOL", 1},
};

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw_bad_input(file + ": safetensors: " + what);
}

std::string squote(const std::string& s) { return "'" + s + "'"; }

std::vector<int64_t> parse_shape(const json& value, const std::string& file, const std::string& name) {
  if (!value.is_array()) fail(file, "tensor " + squote(name) + ": 'shape' must be an array, found " + value.dump());
  std::vector<int64_t> shape;
  for (const auto& dim : value) {
    if (!dim.is_number_unsigned()) {
      fail(file, "tensor " + squote(name) + ": shape entries must be non-negative integers, found " + dim.dump());
    }
    uint64_t d = dim.get<uint64_t>();
    if (d > static_cast<uint64_t>(INT64_MAX)) fail(file, "tensor " + squote(name) + ": dimension " + dim.dump() + " too large");
    shape.push_back(static_cast<int64_t>(d));
  }
  return shape;
}

TensorInfo parse_entry(const std::string& name, const json& entry, const std::string& file) {
  if (!entry.is_object()) fail(file, "tensor " + squote(name) + ": expected an object, found " + entry.dump());
  for (const auto& [key, unused] : entry.items()) {
    (void)unused;
    if (key != "dtype" && key != "shape" && key != "data_offsets") {
      fail(file, "tensor " + squote(name) + ": unexpected field " + squote(key) + " (expected dtype, shape, data_offsets)");
    }
  }
  TensorInfo info;
  info.name = name;
  auto dtype = entry.find("dtype");
  if (dtype == entry.end() || !dtype->is_string()) fail(file, "tensor " + squote(name) + ": missing string field 'dtype'");
  if (!parse_dtype(dtype->get<std::string>(), &info.dtype)) {
    fail(file, "tensor " + squote(name) + ": unknown dtype " + dtype->dump() +
                   " (expected F64, F32, F16, BF16, I64, I32, I16, I8, U8 or BOOL)");
  }
  auto shape = entry.find("shape");
  if (shape == entry.end()) fail(file, "tensor " + squote(name) + ": missing field 'shape'");
  info.shape = parse_shape(*shape, file, name);
  auto offsets = entry.find("data_offsets");
  if (offsets == entry.end() || !offsets->is_array() || offsets->size() != 2 ||
      !(*offsets)[0].is_number_unsigned() || !(*offsets)[1].is_number_unsigned()) {
    fail(file, "tensor " + squote(name) + ": 'data_offsets' must be [begin, end] of non-negative integers");
  }
  info.begin = (*offsets)[0].get<uint64_t>();
  info.end = (*offsets)[1].get<uint64_t>();
  if (info.begin > info.end) {
    fail(file, "tensor " + squote(name) + ": data_offsets begin " + std::to_string(info.begin) + " > end " +
                   std::to_string(info.end));
  }
  uint64_t bytes = dtype_size(info.dtype);
  for (int64_t d : info.shape) {
    uint64_t ud = static_cast<uint64_t>(d);
    if (ud != 0 && bytes > UINT64_MAX / ud) fail(file, "tensor " + squote(name) + ": shape overflows the byte count");
    bytes *= ud;
  }
  if (bytes != info.nbytes()) {
    fail(file, "tensor " + squote(name) + ": " + dtype_name(info.dtype) + " shape " + json(info.shape).dump() +
                   " needs " + std::to_string(bytes) + " bytes but data_offsets span " + std::to_string(info.nbytes()));
  }
  return info;
}

void parse_metadata(const json& value, const std::string& file, std::map<std::string, std::string>* out) {
  if (!value.is_object()) fail(file, "'__metadata__' must be an object of strings, found " + value.dump());
  for (const auto& [key, v] : value.items()) {
    if (!v.is_string()) fail(file, "__metadata__ key " + squote(key) + ": expected a string, found " + v.dump());
    (*out)[key] = v.get<std::string>();
  }
}

// Sorted by begin, the tensors must tile [0, data_size) exactly.
void check_layout(std::vector<TensorInfo>* tensors, uint64_t data_size, const std::string& file) {
  std::stable_sort(tensors->begin(), tensors->end(), [](const TensorInfo& a, const TensorInfo& b) {
    return a.begin != b.begin ? a.begin < b.begin : a.end < b.end;
  });
  uint64_t expected = 0;
  const TensorInfo* previous = nullptr;
  for (const auto& t : *tensors) {
    if (t.end > data_size) {
      fail(file, "tensor " + squote(t.name) + ": data_offsets end " + std::to_string(t.end) +
                     " is past the data section of " + std::to_string(data_size) + " bytes");
    }
    if (t.begin < expected) {
      fail(file, "tensor " + squote(t.name) + ": data_offsets [" + std::to_string(t.begin) + ", " +
                     std::to_string(t.end) + "] overlap tensor " + squote(previous->name) + " ending at " +
                     std::to_string(expected));
    }
    if (t.begin > expected) {
      fail(file, "tensor " + squote(t.name) + ": data_offsets begin " + std::to_string(t.begin) +
                     " leaves a gap (expected " + std::to_string(expected) + ")");
    }
    expected = t.end;
    previous = &t;
  }
  if (expected != data_size) {
    fail(file, "data section has " + std::to_string(data_size) + " bytes but the tensors cover " +
                   std::to_string(expected) + " (trailing bytes)");
  }
}

}  // namespace

const char* dtype_name(DType dtype) {
  for (const auto& e : kDTypes) {
    if (e.dtype == dtype) return e.name;
  }
  return "?";
}

size_t dtype_size(DType dtype) {
  for (const auto& e : kDTypes) {
    if (e.dtype == dtype) return e.size;
  }
  return 0;
}

bool parse_dtype(const std::string& name, DType* out) {
  for (const auto& e : kDTypes) {
    if (name == e.name) {
      *out = e.dtype;
      return true;
    }
  }
  return false;
}

uint64_t TensorInfo::numel() const {
  uint64_t n = 1;
  for (int64_t d : shape) n *= static_cast<uint64_t>(d);
  return n;
}

const TensorInfo* SafetensorsHeader::find(const std::string& name) const {
  for (const auto& t : tensors) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

SafetensorsHeader parse_safetensors_header(const uint8_t* data, size_t size, const std::string& file) {
  if (size < 8) fail(file, "file has " + std::to_string(size) + " bytes, expected at least 8 for the header length");
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | data[i];
  if (n > kMaxSafetensorsHeader) {
    fail(file, "header length " + std::to_string(n) + " exceeds the limit of " + std::to_string(kMaxSafetensorsHeader));
  }
  if (n > size - 8) {
    fail(file, "header length " + std::to_string(n) + " runs past the end of the file (" + std::to_string(size - 8) +
                   " bytes after the length)");
  }
  SafetensorsHeader header;
  header.header_size = n;
  header.data_offset = 8 + n;
  header.data_size = size - header.data_offset;

  // Duplicate keys are invisible after parsing (the last one wins), so the
  // parser callback records top-level keys as they are read.
  std::set<std::string> seen;
  std::string duplicate;
  json::parser_callback_t on_event = [&](int depth, json::parse_event_t event, json& parsed) {
    if (event == json::parse_event_t::key && depth == 1 && duplicate.empty()) {
      std::string key = parsed.get<std::string>();
      if (!seen.insert(key).second) duplicate = key;
    }
    return true;
  };
  json root;
  const char* text = reinterpret_cast<const char*>(data + 8);
  try {
    root = json::parse(text, text + n, on_event);
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    auto cut = what.find("parse error");
    fail(file, "header JSON invalid at header byte " + std::to_string(e.byte) + " (file offset " +
                   std::to_string(8 + e.byte) + "): " + (cut == std::string::npos ? what : what.substr(cut)));
  } catch (const json::exception& e) {
    // e.g. out_of_range for a number literal beyond double range
    std::string what = e.what();
    auto cut = what.find("] ");
    fail(file, "header JSON invalid: " + (cut == std::string::npos ? what : what.substr(cut + 2)));
  }
  if (!duplicate.empty()) fail(file, "duplicate tensor name " + squote(duplicate) + " in header");
  if (!root.is_object()) fail(file, "header must be a JSON object, found " + std::string(root.type_name()));

  for (const auto& [name, entry] : root.items()) {
    if (name == "__metadata__") {
      parse_metadata(entry, file, &header.metadata);
    } else {
      header.tensors.push_back(parse_entry(name, entry, file));
    }
  }
  check_layout(&header.tensors, header.data_size, file);
  return header;
}

}  // namespace sensvla

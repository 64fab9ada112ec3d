// libFuzzer target: the safetensors header parser must either accept a file
// or reject it with sensvla::Error; never crash, hang or read out of bounds.
#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "core/safetensors_header.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    auto header = sensvla::parse_safetensors_header(data, size, "fuzz");
    // Accepted: every tensor must lie inside the input.
    for (const auto& t : header.tensors) {
      if (header.data_offset + t.end > size) __builtin_trap();
    }
  } catch (const sensvla::Error&) {
  }
  return 0;
}

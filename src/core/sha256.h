// SHA-256 (FIPS 180-4), incremental, for content checksums of tensors and
// cache keys. Torch-free.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace sensvla {

class Sha256 {
 public:
  Sha256();
  void update(const void* data, size_t size);
  std::array<uint8_t, 32> digest();  // finalises; the object must not be updated after
  std::string hex_digest();

 private:
  void compress(const uint8_t* block);
  std::array<uint32_t, 8> state_;
  std::array<uint8_t, 64> buffer_{};
  size_t buffered_ = 0;
  uint64_t total_bytes_ = 0;
};

std::string sha256_hex(const void* data, size_t size);

}  // namespace sensvla

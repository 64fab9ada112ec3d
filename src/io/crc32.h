// CRC-32 as MCAP uses it (the zlib/PNG polynomial 0xEDB88320, reflected,
// initial value and final xor 0xFFFFFFFF). Incremental, so the writer can
// checksum the data section as it streams out.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sensvla::io {

// Continues a CRC: crc32_update(crc32_update(0, a), b) == crc32(a + b).
uint32_t crc32_update(uint32_t crc, const void* data, size_t size);
inline uint32_t crc32(const void* data, size_t size) { return crc32_update(0, data, size); }

}  // namespace sensvla::io

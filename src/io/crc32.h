// CRC-32 as MCAP uses it (the zlib/PNG polynomial 0xEDB88320, reflected,
// initial value and final xor 0xFFFFFFFF). Incremental, so the writer can
// checksum the data section as it streams out.
//
// crc32_update() runs on ISA-L's crc32_gzip_refl (PCLMULQDQ/AVX-512 folding,
// dispatched at run time: ~43 GB/s here against zlib crc32_z's ~4.9 GB/s,
// which had made CRCs 14 % of a full-file read); crc32_reference() is a plain
// slicing-by-8 loop kept to test it against.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sensvla::io {

// Continues a CRC: crc32_update(crc32_update(0, a), b) == crc32(a + b).
uint32_t crc32_update(uint32_t crc, const void* data, size_t size);
inline uint32_t crc32(const void* data, size_t size) { return crc32_update(0, data, size); }
uint32_t crc32_reference(uint32_t crc, const void* data, size_t size);
// CRC of a + b from crc(a), crc(b) and b's length, in O(log size_b): the
// writer already has a stored chunk's CRC and need not checksum it twice.
uint32_t crc32_combine(uint32_t crc_a, uint32_t crc_b, uint64_t size_b);

}  // namespace sensvla::io

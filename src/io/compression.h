// Chunk compression for MCAP: "zstd" (a zstd frame), "lz4" (an LZ4 frame,
// not a raw block, as the MCAP spec and the official libraries use) or ""
// (stored). Decompression knows the expected size from the chunk record and
// fails, rather than over-allocating, when the data disagrees.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace sensvla::io {

enum class Compression { None, Zstd, Lz4 };

// The MCAP name of a compression ("", "zstd", "lz4").
const char* compression_name(Compression c);
// Parses an MCAP name or a CLI spelling ("none" is accepted for ""); throws BadInput.
Compression parse_compression(const std::string& name);

// Appends the compressed form of [data, data + size) to *out (cleared first).
// level: zstd level (ignored for lz4 and none).
void compress(Compression c, const uint8_t* data, size_t size, std::vector<uint8_t>* out, int level = 1);

// Decompresses into *out, which is resized to exactly `uncompressed_size`.
// Returns false with *error set when the data is corrupt, the compression is
// unknown or the result has another size; never throws on bad data.
bool decompress(const std::string& compression, const uint8_t* data, size_t size, uint64_t uncompressed_size,
                std::vector<uint8_t>* out, std::string* error);

}  // namespace sensvla::io

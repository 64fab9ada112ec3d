// Chunk compression for MCAP: "zstd" (a zstd frame), "lz4" (an LZ4 frame,
// not a raw block, as the MCAP spec and the official libraries use) or ""
// (stored). Decompression knows the expected size from the chunk record and
// fails, rather than over-allocating, when the data disagrees.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <memory>
#include <vector>

namespace sensvla::io {

enum class Compression { None, Zstd, Lz4 };

// A growable byte buffer that does not zero what it allocates: chunk
// buffers are overwritten by the codec at once, and zero-filling 4 MiB per
// chunk (what std::vector::resize does) cost more than the decompression.
namespace detail {
struct BufferRelease {
  size_t mapped_bytes = 0;  // > 0: munmap that many bytes, else delete[]
  void operator()(uint8_t* p) const;
};
}  // namespace detail

class ByteBuffer {
 public:
  // Heap: operator new. Mapping: an anonymous mapping of its own, populated
  // in one call (MAP_POPULATE) rather than page by page, for buffers that
  // outlive many short-lived ones (cached chunks). On the malloc heap they
  // took the space that freed batch tensors had left, so each new batch
  // landed on fresh pages and faulted them in again: the loader's
  // collation went from ~0.1 to ~2 ms per sample on the 2-core VM.
  enum class Storage { Heap, Mapping };
  ByteBuffer() = default;
  explicit ByteBuffer(Storage storage) : storage_(storage) {}

  uint8_t* data() { return data_.get(); }
  const uint8_t* data() const { return data_.get(); }
  size_t size() const { return size_; }
  // Sets the size to n, keeping the first min(n, size()) bytes; new bytes
  // are uninitialised. Throws std::bad_alloc when no memory is left.
  void resize(size_t n);

 private:
  using Release = detail::BufferRelease;
  Storage storage_ = Storage::Heap;
  std::unique_ptr<uint8_t[], Release> data_;
  size_t size_ = 0, capacity_ = 0;
};

// The MCAP name of a compression ("", "zstd", "lz4").
const char* compression_name(Compression c);

// Replaces *out with the compressed form of [data, data + size).
// level: zstd level (ignored for lz4 and none).
void compress(Compression c, const uint8_t* data, size_t size, ByteBuffer* out, int level = 1);

// Decompresses into *out, which is resized to exactly `uncompressed_size`.
// Returns false with *error set when the data is corrupt, the compression is
// unknown or the result has another size; never throws on bad data.
bool decompress(const std::string& compression, const uint8_t* data, size_t size, uint64_t uncompressed_size,
                ByteBuffer* out, std::string* error);

}  // namespace sensvla::io

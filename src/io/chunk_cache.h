// A bounded, thread-safe LRU cache of decompressed MCAP chunk records.
//
// Sample assembly reads a short time range per sample; consecutive samples
// of a sequence (evaluation order, or neighbours drawn into one prefetch
// window) fall into the same few chunks, and without a cache every sample
// decompressed and CRC-checked the same 4 MiB again. Readers that share a
// cache (ReaderOptions::chunk_cache) look a chunk up by (file name, file
// size, chunk offset) before decompressing it, and insert what they
// decompressed once its CRC has been checked, so a cached chunk holds
// exactly the bytes an uncached read would produce.
//
// The byte bound counts the uncompressed records held by the cache. An
// entry handed out stays valid while its holder keeps the shared pointer,
// even after eviction, so the memory in use can briefly exceed the bound by
// what readers are still looking at (one or two chunks per reader). A chunk
// larger than the whole bound is not cached. Torch-free.
#pragma once

#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

#include "io/compression.h"

namespace sensvla::io {

class ChunkCache {
 public:
  using Records = std::shared_ptr<const ByteBuffer>;

  struct Stats {
    uint64_t hits = 0, misses = 0, evictions = 0;
    uint64_t bytes = 0;    // held now
    uint64_t entries = 0;  // held now
  };

  explicit ChunkCache(uint64_t capacity_bytes);

  // The records of the chunk at `chunk_offset` of `file` (whose size is
  // `file_size`), or null. A hit makes the entry the most recently used.
  Records find(const std::string& file, uint64_t file_size, uint64_t chunk_offset);
  // Stores `records` (replacing an entry under the same key), then evicts
  // least recently used entries until the bound holds again.
  void insert(const std::string& file, uint64_t file_size, uint64_t chunk_offset, Records records);

  uint64_t capacity() const { return capacity_; }
  Stats stats() const;

 private:
  struct Key {
    std::string file;
    uint64_t file_size = 0, offset = 0;
    bool operator==(const Key& o) const { return offset == o.offset && file_size == o.file_size && file == o.file; }
  };
  struct KeyHash {
    size_t operator()(const Key& k) const;
  };
  struct Entry {
    Key key;
    Records records;
  };

  const uint64_t capacity_;
  mutable std::mutex mutex_;
  std::list<Entry> lru_;  // most recently used first
  std::unordered_map<Key, std::list<Entry>::iterator, KeyHash> by_key_;
  Stats stats_;
};

}  // namespace sensvla::io

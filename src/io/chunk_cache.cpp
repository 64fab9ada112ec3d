// LRU cache of decompressed chunk records (see chunk_cache.h).
#include "io/chunk_cache.h"

#include <functional>

namespace sensvla::io {

size_t ChunkCache::KeyHash::operator()(const Key& k) const {
  size_t h = std::hash<std::string>{}(k.file);
  h ^= std::hash<uint64_t>{}(k.offset) + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  h ^= std::hash<uint64_t>{}(k.file_size) + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  return h;
}

ChunkCache::ChunkCache(uint64_t capacity_bytes) : capacity_(capacity_bytes) {}

ChunkCache::Records ChunkCache::find(const std::string& file, uint64_t file_size, uint64_t chunk_offset) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = by_key_.find(Key{file, file_size, chunk_offset});
  if (it == by_key_.end()) {
    ++stats_.misses;
    return nullptr;
  }
  ++stats_.hits;
  lru_.splice(lru_.begin(), lru_, it->second);
  return it->second->records;
}

void ChunkCache::insert(const std::string& file, uint64_t file_size, uint64_t chunk_offset, Records records) {
  if (!records || records->size() > capacity_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  Key key{file, file_size, chunk_offset};
  auto it = by_key_.find(key);
  if (it != by_key_.end()) {  // another reader decompressed it meanwhile
    stats_.bytes -= it->second->records->size();
    lru_.erase(it->second);
    by_key_.erase(it);
  }
  stats_.bytes += records->size();
  lru_.push_front(Entry{key, std::move(records)});
  by_key_.emplace(std::move(key), lru_.begin());
  while (stats_.bytes > capacity_) {
    const Entry& last = lru_.back();
    stats_.bytes -= last.records->size();
    by_key_.erase(last.key);
    lru_.pop_back();
    ++stats_.evictions;
  }
  stats_.entries = lru_.size();
}

ChunkCache::Stats ChunkCache::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Stats s = stats_;
  s.entries = lru_.size();
  return s;
}

}  // namespace sensvla::io

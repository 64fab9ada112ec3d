// zstd and LZ4-frame codecs behind the small API of compression.h. Contexts
// are kept per thread: creating a zstd context costs more than decompressing
// a small chunk.
#include "io/compression.h"

#include <lz4frame.h>
#include <sys/mman.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <new>

#include "core/error.h"

namespace sensvla::io {
namespace {

struct ZstdContexts {
  ZSTD_CCtx* c = ZSTD_createCCtx();
  ZSTD_DCtx* d = ZSTD_createDCtx();
  ~ZstdContexts() {
    ZSTD_freeCCtx(c);
    ZSTD_freeDCtx(d);
  }
};

ZstdContexts& zstd_contexts() {
  thread_local ZstdContexts contexts;
  return contexts;
}

struct Lz4DContext {
  LZ4F_dctx* ctx = nullptr;
  Lz4DContext() { LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION); }
  ~Lz4DContext() { LZ4F_freeDecompressionContext(ctx); }
};

bool lz4_decompress(const uint8_t* data, size_t size, ByteBuffer* out, std::string* error) {
  thread_local Lz4DContext d;
  LZ4F_resetDecompressionContext(d.ctx);
  size_t in_at = 0, out_at = 0;
  while (in_at < size) {
    size_t in_n = size - in_at, out_n = out->size() - out_at;
    size_t hint = LZ4F_decompress(d.ctx, out->data() + out_at, &out_n, data + in_at, &in_n, nullptr);
    if (LZ4F_isError(hint)) {
      *error = std::string("lz4: ") + LZ4F_getErrorName(hint);
      return false;
    }
    in_at += in_n;
    out_at += out_n;
    if (hint == 0) break;  // frame complete
    if (in_n == 0 && out_n == 0) {
      *error = "lz4: output larger than the chunk's uncompressed_size";
      return false;
    }
    if (in_at == size) {
      *error = "lz4: frame is truncated";
      return false;
    }
  }
  if (out_at != out->size()) {
    *error = "lz4: decompressed " + std::to_string(out_at) + " bytes, expected " + std::to_string(out->size());
    return false;
  }
  return true;
}

}  // namespace

void detail::BufferRelease::operator()(uint8_t* p) const {
  if (mapped_bytes > 0) {
    munmap(p, mapped_bytes);
  } else {
    delete[] p;
  }
}

void ByteBuffer::resize(size_t n) {
  if (n > capacity_) {
    // Grow by at least half again, so a run of slightly larger chunks does
    // not reallocate every time.
    size_t capacity = std::max(n, capacity_ + capacity_ / 2);
    std::unique_ptr<uint8_t[], Release> bigger;
    if (storage_ == Storage::Mapping) {
      const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
      capacity = (capacity + page - 1) / page * page;
      void* p = mmap(nullptr, capacity, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_POPULATE, -1, 0);
      if (p == MAP_FAILED) throw std::bad_alloc();
      bigger = std::unique_ptr<uint8_t[], Release>(static_cast<uint8_t*>(p), Release{capacity});
    } else {
      bigger = std::unique_ptr<uint8_t[], Release>(new uint8_t[capacity], Release{0});
    }
    if (size_ > 0) std::memcpy(bigger.get(), data_.get(), size_);
    data_ = std::move(bigger);
    capacity_ = capacity;
  }
  size_ = n;
}

const char* compression_name(Compression c) {
  switch (c) {
    case Compression::Zstd: return "zstd";
    case Compression::Lz4: return "lz4";
    case Compression::None: break;
  }
  return "";
}

void compress(Compression c, const uint8_t* data, size_t size, ByteBuffer* out, int level) {
  if (c == Compression::None) {
    out->resize(size);
    if (size > 0) std::memcpy(out->data(), data, size);
  } else if (c == Compression::Zstd) {
    out->resize(ZSTD_compressBound(size));
    size_t n = ZSTD_compressCCtx(zstd_contexts().c, out->data(), out->size(), data, size, level);
    if (ZSTD_isError(n)) throw_internal(std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
    out->resize(n);
  } else {
    LZ4F_preferences_t prefs;
    std::memset(&prefs, 0, sizeof(prefs));
    prefs.frameInfo.contentSize = size;  // lets readers size their buffer up front
    out->resize(LZ4F_compressFrameBound(size, &prefs));
    size_t n = LZ4F_compressFrame(out->data(), out->size(), data, size, &prefs);
    if (LZ4F_isError(n)) throw_internal(std::string("lz4 compression failed: ") + LZ4F_getErrorName(n));
    out->resize(n);
  }
}

bool decompress(const std::string& compression, const uint8_t* data, size_t size, uint64_t uncompressed_size,
                ByteBuffer* out, std::string* error) {
  // A corrupt size field must not make us allocate terabytes: neither codec
  // expands data by more than ~255x (lz4) or a bit more for zstd's RLE
  // blocks, so a claim beyond 1024x the input (plus slack) is impossible.
  if (!compression.empty() && uncompressed_size > static_cast<uint64_t>(size) * 1024 + (1 << 20)) {
    *error = "uncompressed_size " + std::to_string(uncompressed_size) + " impossible for " +
             std::to_string(size) + " compressed bytes";
    return false;
  }
  if (compression.empty()) {
    if (uncompressed_size != size) {
      *error = "stored chunk holds " + std::to_string(size) + " bytes, uncompressed_size says " +
               std::to_string(uncompressed_size);
      return false;
    }
    out->resize(size);
    if (size > 0) std::memcpy(out->data(), data, size);
    return true;
  }
  out->resize(uncompressed_size);
  if (compression == "zstd") {
    size_t n = ZSTD_decompressDCtx(zstd_contexts().d, out->data(), out->size(), data, size);
    if (ZSTD_isError(n)) {
      *error = std::string("zstd: ") + ZSTD_getErrorName(n);
      return false;
    }
    if (n != uncompressed_size) {
      *error = "zstd: decompressed " + std::to_string(n) + " bytes, expected " + std::to_string(uncompressed_size);
      return false;
    }
    return true;
  }
  if (compression == "lz4") return lz4_decompress(data, size, out, error);
  *error = "unsupported compression '" + compression + "'";
  return false;
}

}  // namespace sensvla::io

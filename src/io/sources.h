// The two I/O seams of the MCAP code, so that tests and fuzzers run on
// in-memory buffers and the tools on files:
//   ByteSource — the whole input as one contiguous, read-only span (a memory
//                mapping of a file, or a buffer held in memory);
//   Sink       — an append-only output (an atomically committed file, or a
//                growing buffer).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace sensvla {
class MappedFile;
class AtomicFile;
}  // namespace sensvla

namespace sensvla::io {

class ByteSource {
 public:
  virtual ~ByteSource() = default;
  virtual const uint8_t* data() const = 0;
  virtual size_t size() const = 0;
  // A name for error messages (a path, or "<memory>").
  virtual const std::string& name() const = 0;
  // Hint that [offset, offset + length) is about to be read. A mapped file
  // faults the range in with one call (MADV_POPULATE_READ) instead of one
  // page fault per 4 KiB page, which on a virtual machine cost a third of a
  // full read; the reader calls it from its prefetch thread.
  virtual void prefetch(size_t offset, size_t length) const {
    (void)offset;
    (void)length;
  }
};

// Maps a file (MappedFile); throws BadInput naming the path.
std::shared_ptr<ByteSource> open_file_source(const std::string& path);
// Owns a copy of the bytes.
std::shared_ptr<ByteSource> memory_source(std::string bytes, std::string name = "<memory>");
// Views bytes the caller keeps alive (fuzzers).
std::shared_ptr<ByteSource> view_source(const uint8_t* data, size_t size, std::string name = "<memory>");

class Sink {
 public:
  virtual ~Sink() = default;
  virtual void write(const void* data, size_t size) = 0;
  // Makes the output durable and visible (renames a temporary file into
  // place). Without commit() a file sink leaves nothing behind.
  virtual void commit() = 0;
};

// Buffered writes to an AtomicFile at `path`.
std::unique_ptr<Sink> file_sink(const std::string& path);

// Appends to a string owned by the caller (tests).
class StringSink : public Sink {
 public:
  explicit StringSink(std::string* out) : out_(out) {}
  void write(const void* data, size_t size) override { out_->append(static_cast<const char*>(data), size); }
  void commit() override {}

 private:
  std::string* out_;
};

}  // namespace sensvla::io

// File and memory implementations of ByteSource and Sink.
#include "io/sources.h"

#include <algorithm>
#include <cstring>

#include "core/atomic_file.h"
#include "core/mapped_file.h"

namespace sensvla::io {
namespace {

class MappedSource : public ByteSource {
 public:
  explicit MappedSource(std::shared_ptr<MappedFile> file) : file_(std::move(file)) {}
  const uint8_t* data() const override { return file_->data(); }
  size_t size() const override { return file_->size(); }
  const std::string& name() const override { return file_->path(); }
  void prefetch(size_t offset, size_t length) const override {
    if (offset < file_->size()) file_->populate(offset, std::min(length, file_->size() - offset));
  }

 private:
  std::shared_ptr<MappedFile> file_;
};

class MemorySource : public ByteSource {
 public:
  MemorySource(std::string bytes, std::string name) : bytes_(std::move(bytes)), name_(std::move(name)) {}
  const uint8_t* data() const override { return reinterpret_cast<const uint8_t*>(bytes_.data()); }
  size_t size() const override { return bytes_.size(); }
  const std::string& name() const override { return name_; }

 private:
  std::string bytes_, name_;
};

class ViewSource : public ByteSource {
 public:
  ViewSource(const uint8_t* data, size_t size, std::string name) : data_(data), size_(size), name_(std::move(name)) {}
  const uint8_t* data() const override { return data_; }
  size_t size() const override { return size_; }
  const std::string& name() const override { return name_; }

 private:
  const uint8_t* data_;
  size_t size_;
  std::string name_;
};

// Collects small writes into 4 MiB blocks so a writer emitting many small
// records makes few system calls; large writes go straight through.
class FileSink : public Sink {
 public:
  explicit FileSink(const std::string& path) : file_(path) { buffer_.reserve(kBlock); }
  void write(const void* data, size_t size) override {
    if (buffer_.size() + size > kBlock) flush();
    if (size >= kBlock) {
      file_.write(data, size);
    } else {
      const auto* p = static_cast<const uint8_t*>(data);
      buffer_.insert(buffer_.end(), p, p + size);
    }
  }
  void commit() override {
    flush();
    file_.commit();
  }

 private:
  static constexpr size_t kBlock = 4 << 20;
  void flush() {
    if (!buffer_.empty()) file_.write(buffer_.data(), buffer_.size());
    buffer_.clear();
  }
  AtomicFile file_;
  std::vector<uint8_t> buffer_;
};

}  // namespace

std::shared_ptr<ByteSource> open_file_source(const std::string& path) {
  return std::make_shared<MappedSource>(MappedFile::open(path));
}

std::shared_ptr<ByteSource> memory_source(std::string bytes, std::string name) {
  return std::make_shared<MemorySource>(std::move(bytes), std::move(name));
}

std::shared_ptr<ByteSource> view_source(const uint8_t* data, size_t size, std::string name) {
  return std::make_shared<ViewSource>(data, size, std::move(name));
}

std::unique_ptr<Sink> file_sink(const std::string& path) { return std::make_unique<FileSink>(path); }

}  // namespace sensvla::io

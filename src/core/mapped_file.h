// A read-only view of a whole file through mmap, shared by the safetensors
// and MCAP readers. Torch-free.
//
// The mapping is MAP_PRIVATE with write permission: callers (e.g. a torch
// tensor viewing the bytes) may modify pages in place without touching the
// file on disk; only the modified pages are copied.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace sensvla {

class MappedFile {
 public:
  // Throws a BadInput error naming the path if it cannot be opened or mapped.
  static std::shared_ptr<MappedFile> open(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  const std::string& path() const { return path_; }
  uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

  // Fault [offset, offset + length) into this process now (MADV_POPULATE_READ
  // where the kernel has it, else one touch per page).
  void populate(size_t offset, size_t length) const;
  // Bytes of this mapping resident in the process (from /proc/self/smaps):
  // counts only pages that were actually touched.
  size_t resident_bytes() const;

 private:
  MappedFile(std::string path, uint8_t* data, size_t size)
      : path_(std::move(path)), data_(data), size_(size) {}
  std::string path_;
  uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace sensvla

// Atomic file output: write to a temporary file beside the target, then
// fsync and rename over it. Readers see either the old file or the complete
// new one; a failure or crash never leaves a partial file under the target
// name. Torch-free.
#pragma once

#include <cstddef>
#include <string>

namespace sensvla {

class AtomicFile {
 public:
  // Creates the temporary file; throws BadInput if the directory is not writable.
  explicit AtomicFile(std::string path);
  ~AtomicFile();  // removes the temporary unless commit() succeeded
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(const void* data, size_t size);
  // Flushes, fsyncs and renames into place (and fsyncs the directory).
  void commit();
  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_path_; }

 private:
  std::string path_;
  std::string temp_path_;
  int fd_ = -1;
  bool committed_ = false;
};

// Whole-file convenience wrapper.
void write_file_atomic(const std::string& path, const std::string& contents);

// Reads a whole file; throws BadInput naming the path if it cannot.
std::string read_file(const std::string& path);

}  // namespace sensvla

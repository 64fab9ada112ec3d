// Atomic file and directory output: write to a temporary beside the
// target, fsync it, then rename it over the target. Readers see either the
// old file (directory) or the complete new one; a failure or crash never
// leaves a partial one under the target name. Torch-free.
#pragma once

#include <cstddef>
#include <functional>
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

// Replaces the directory DIR as a whole (checkpoints, evaluation and
// pretraining outputs). fill(staging) writes the new contents into
// PARENT/.staging-NAME (created empty); every file in it and the directory
// are fsynced, and it is renamed to DIR. POSIX cannot rename over a
// non-empty directory, so a previous DIR goes aside first:
//   .staging-NAME -> (DIR -> .old-NAME) -> DIR, then .old-NAME removed;
// a crash between the two renames leaves .old-NAME, which
// recover_replaced_dir() (and the next replacement) puts back. If fill
// throws, the staging directory is removed and DIR is unchanged. PARENT is
// created when missing.
void replace_dir_atomic(const std::string& dir, const std::function<void(const std::string& staging)>& fill);

// Finishes or undoes an interrupted replace_dir_atomic() of DIR:
// PARENT/.old-NAME is renamed back when DIR is missing and removed when DIR
// is complete; a leftover PARENT/.staging-NAME is removed.
void recover_replaced_dir(const std::string& dir);

}  // namespace sensvla

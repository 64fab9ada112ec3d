// See atomic_file.h.
#include "core/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "core/error.h"

namespace sensvla {
namespace fs = std::filesystem;
namespace {

std::string parent_dir(const std::string& path) {
  auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

std::string temp_name(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  auto slash = path.find_last_of('/');
  std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  return dir + "." + base + ".tmp-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
}

void fsync_path(const fs::path& path, bool directory) {
  const int fd = ::open(path.c_str(), (directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY) | O_CLOEXEC);
  if (fd < 0) throw_bad_input(path.string() + ": cannot open to sync: " + std::strerror(errno));
  ::fsync(fd);
  ::close(fd);
}

void sync_tree(const fs::path& dir) {
  for (const auto& e : fs::recursive_directory_iterator(dir)) fsync_path(e.path(), e.is_directory());
  fsync_path(dir, true);
}

// PARENT/.staging-NAME and PARENT/.old-NAME of a directory DIR.
fs::path beside(const fs::path& dir, const char* prefix) {
  return dir.parent_path() / (prefix + dir.filename().string());
}

fs::path target_path(const std::string& dir) {
  fs::path p = fs::absolute(dir).lexically_normal();
  if (!p.has_filename()) p = p.parent_path();  // "out/" names "out"
  return p;
}

}  // namespace

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)), temp_path_(temp_name(path_)) {
  fd_ = ::open(temp_path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd_ < 0) throw_bad_input(path_ + ": cannot create output file: " + std::strerror(errno));
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) ::unlink(temp_path_.c_str());
}

void AtomicFile::write(const void* data, size_t size) {
  auto* p = static_cast<const char*>(data);
  while (size > 0) {
    ssize_t n = ::write(fd_, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw_bad_input(path_ + ": write failed: " + std::strerror(errno));
    p += n;
    size -= static_cast<size_t>(n);
  }
}

void AtomicFile::commit() {
  if (::fsync(fd_) != 0) throw_bad_input(path_ + ": fsync failed: " + std::strerror(errno));
  if (::close(fd_) != 0) {
    fd_ = -1;
    throw_bad_input(path_ + ": close failed: " + std::strerror(errno));
  }
  fd_ = -1;
  if (::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    throw_bad_input(path_ + ": cannot rename into place: " + std::strerror(errno));
  }
  committed_ = true;
  int dir = ::open(parent_dir(path_).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
}

void write_file_atomic(const std::string& path, const std::string& contents) {
  AtomicFile out(path);
  out.write(contents.data(), contents.size());
  out.commit();
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw_bad_input(path + ": cannot open for reading");
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) throw_bad_input(path + ": read failed");
  return buf.str();
}

void recover_replaced_dir(const std::string& dir) {
  const fs::path target = target_path(dir), old = beside(target, ".old-");
  std::error_code ec;
  fs::remove_all(beside(target, ".staging-"), ec);
  if (!fs::exists(old, ec)) return;
  if (fs::exists(target, ec)) {
    fs::remove_all(old, ec);
  } else {
    fs::rename(old, target, ec);
    if (ec) throw_bad_input(old.string() + ": cannot put back as " + target.string() + ": " + ec.message());
  }
}

void replace_dir_atomic(const std::string& dir, const std::function<void(const std::string& staging)>& fill) {
  const fs::path target = target_path(dir), staging = beside(target, ".staging-"), old = beside(target, ".old-");
  std::error_code ec;
  fs::create_directories(target.parent_path(), ec);
  if (ec) throw_bad_input(target.parent_path().string() + ": cannot create: " + ec.message());
  recover_replaced_dir(target.string());
  fs::create_directories(staging, ec);
  if (ec) throw_bad_input(staging.string() + ": cannot create: " + ec.message());
  try {
    fill(staging.string());
    sync_tree(staging);
    if (fs::exists(target)) fs::rename(target, old);
    fs::rename(staging, target);
    fsync_path(target.parent_path(), true);
  } catch (...) {
    fs::remove_all(staging, ec);
    if (fs::exists(old, ec) && !fs::exists(target, ec)) fs::rename(old, target, ec);
    throw;
  }
  fs::remove_all(old, ec);
}

}  // namespace sensvla

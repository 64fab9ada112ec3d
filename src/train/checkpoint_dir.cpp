// Atomic checkpoint directories (see checkpoint_dir.h).
#include "train/checkpoint_dir.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "core/error.h"

namespace sensvla::train {
namespace fs = std::filesystem;

namespace {

void fsync_path(const fs::path& path, bool directory) {
  int fd = ::open(path.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0) throw_bad_input(path.string() + ": cannot open to sync: " + std::strerror(errno));
  ::fsync(fd);
  ::close(fd);
}

void sync_tree(const fs::path& dir) {
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    fsync_path(e.path(), e.is_directory());
  }
  fsync_path(dir, true);
}

// Moves `staging` to `target`, replacing a previous `target` directory.
void replace_dir(const fs::path& staging, const fs::path& target) {
  const fs::path old = target.parent_path() / (".old-" + target.filename().string());
  std::error_code ec;
  fs::remove_all(old, ec);
  if (fs::exists(target)) fs::rename(target, old);
  fs::rename(staging, target);
  fsync_path(target.parent_path(), true);
  fs::remove_all(old, ec);
}

}  // namespace

void write_checkpoint_dir(const std::string& run_dir, const std::string& name,
                          const std::function<void(const std::string& staging)>& fill) {
  const fs::path root(run_dir);
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec) throw_bad_input(run_dir + ": cannot create the run directory: " + ec.message());
  const fs::path staging = root / (".staging-" + name);
  fs::remove_all(staging, ec);
  fs::create_directories(staging, ec);
  if (ec) throw_bad_input(staging.string() + ": cannot create: " + ec.message());
  try {
    fill(staging.string());
    sync_tree(staging);
    replace_dir(staging, root / name);
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
}

void copy_checkpoint_dir(const std::string& run_dir, const std::string& from, const std::string& to) {
  const fs::path source = fs::path(run_dir) / from;
  if (!fs::is_directory(source)) throw_bad_input(source.string() + ": no such checkpoint directory");
  write_checkpoint_dir(run_dir, to, [&](const std::string& staging) {
    fs::copy(source, staging, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  });
}

void recover_checkpoints(const std::string& run_dir) {
  if (!fs::is_directory(run_dir)) return;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(run_dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(".staging-", 0) == 0) {
      fs::remove_all(e.path(), ec);
    } else if (n.rfind(".old-", 0) == 0) {
      const fs::path target = e.path().parent_path() / n.substr(5);
      if (fs::exists(target)) {
        fs::remove_all(e.path(), ec);
      } else {
        fs::rename(e.path(), target);
      }
    }
  }
}

std::vector<int64_t> step_checkpoints(const std::string& run_dir) {
  std::vector<int64_t> steps;
  if (!fs::is_directory(run_dir)) return steps;
  for (const auto& e : fs::directory_iterator(run_dir)) {
    const std::string n = e.path().filename().string();
    if (!e.is_directory() || n.rfind("step-", 0) != 0 || n.size() == 5) continue;
    if (n.find_first_not_of("0123456789", 5) != std::string::npos) continue;
    steps.push_back(std::stoll(n.substr(5)));
  }
  std::sort(steps.begin(), steps.end());
  return steps;
}

void prune_step_checkpoints(const std::string& run_dir, int keep) {
  auto steps = step_checkpoints(run_dir);
  std::error_code ec;
  for (size_t i = 0; i + std::max(keep, 0) < steps.size(); ++i) {
    fs::remove_all(fs::path(run_dir) / ("step-" + std::to_string(steps[i])), ec);
  }
}

}  // namespace sensvla::train

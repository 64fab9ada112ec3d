// Atomic checkpoint directories (see checkpoint_dir.h).
#include "train/checkpoint_dir.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "core/atomic_file.h"
#include "core/error.h"

namespace sensvla::train {
namespace fs = std::filesystem;

void write_checkpoint_dir(const std::string& run_dir, const std::string& name,
                          const std::function<void(const std::string& staging)>& fill) {
  std::error_code ec;
  fs::create_directories(run_dir, ec);
  if (ec) throw_bad_input(run_dir + ": cannot create the run directory: " + ec.message());
  replace_dir_atomic((fs::path(run_dir) / name).string(), fill);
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
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(run_dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(".staging-", 0) == 0) names.push_back(n.substr(9));
    if (n.rfind(".old-", 0) == 0) names.push_back(n.substr(5));
  }
  for (const auto& n : names) recover_replaced_dir((fs::path(run_dir) / n).string());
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

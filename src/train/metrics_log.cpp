// Metrics JSON lines (see metrics_log.h).
#include "train/metrics_log.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace sensvla::train {

MetricsLog::MetricsLog(std::string path, int64_t keep_through_step) : path_(std::move(path)) {
  if (keep_through_step >= 0 && std::filesystem::exists(path_)) {
    std::istringstream in(read_file(path_));
    std::string line, kept;
    while (std::getline(in, line)) {
      if (in.eof()) break;  // no newline: a torn final line
      nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_discarded() || !j.contains("step")) continue;
      if (j["step"].get<int64_t>() <= keep_through_step) kept += line + "\n";
    }
    write_file_atomic(path_, kept);
  }
  file_ = std::fopen(path_.c_str(), keep_through_step >= 0 ? "a" : "w");
  if (file_ == nullptr) throw_bad_input(path_ + ": cannot open for writing: " + std::strerror(errno));
}

MetricsLog::~MetricsLog() {
  if (file_ != nullptr) std::fclose(file_);
}

void MetricsLog::append(const nlohmann::json& record) {
  if (!record.contains("step")) throw_internal("MetricsLog: record without \"step\"");
  std::string line = record.dump() + "\n";
  if (std::fwrite(line.data(), 1, line.size(), file_) != line.size() || std::fflush(file_) != 0)
    throw_bad_input(path_ + ": write failed: " + std::strerror(errno));
}

}  // namespace sensvla::train

// RUN_DIR/metrics.jsonl: one JSON object per line (step, epoch, losses, lr
// per group, grad norm, samples/s, validation figures). Each line is
// written whole and flushed, so a killed run loses at most the line being
// written. On resume the log is cut back to the checkpoint's step, so the
// resumed run's lines replace the ones it recomputes and the file equals
// that of an uninterrupted run. Torch-free.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace sensvla::train {

class MetricsLog {
 public:
  // Opens `path` for appending. With keep_through_step >= 0, first drops
  // every line whose "step" is greater (and a torn last line).
  MetricsLog(std::string path, int64_t keep_through_step = -1);
  ~MetricsLog();
  MetricsLog(const MetricsLog&) = delete;
  MetricsLog& operator=(const MetricsLog&) = delete;

  void append(const nlohmann::json& record);  // record must hold "step"
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
};

}  // namespace sensvla::train

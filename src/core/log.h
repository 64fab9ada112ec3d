// Levelled, timestamped logging to stderr (stdout is reserved for a command's
// own output, e.g. --json). Level from SENSVLA_LOG_LEVEL (debug, info, warn,
// error) or set_log_level().
//
//   SENSVLA_LOG(Info) << "loaded " << n << " tensors";
#pragma once

#include <sstream>
#include <string>

namespace sensvla {

enum class LogLevel { Debug = 0, Info = 1, Warn = 2, Error = 3, Off = 4 };

void set_log_level(LogLevel level);
LogLevel log_level();
// Parses "debug", "info", "warn", "error", "off"; throws BadInput otherwise.
LogLevel parse_log_level(const std::string& name);

class LogLine {
 public:
  explicit LogLine(LogLevel level) : level_(level) {}
  ~LogLine();
  template <class T>
  LogLine& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  LogLevel level_;
  std::ostringstream stream_;
};

}  // namespace sensvla

#define SENSVLA_LOG(level)                                                       \
  if (::sensvla::LogLevel::level < ::sensvla::log_level()) {                     \
  } else                                                                         \
    ::sensvla::LogLine(::sensvla::LogLevel::level)

// Numbers as text (see format.h).
#include "core/format.h"

#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace sensvla {

namespace {

// snprintf into a string of whatever length the conversion needs.
template <class... Args>
std::string printf_string(const char* format, Args... args) {
  char buf[64];
  const int n = std::snprintf(buf, sizeof buf, format, args...);
  if (n < 0) throw_internal(std::string("format: bad format \"") + format + "\"");
  if (static_cast<size_t>(n) < sizeof buf) return std::string(buf, static_cast<size_t>(n));
  std::string out(static_cast<size_t>(n), '\0');
  std::snprintf(out.data(), out.size() + 1, format, args...);
  return out;
}

}  // namespace

std::string format_fixed(double value, int decimals) { return printf_string("%.*f", decimals, value); }

std::string format_number(const char* printf_format, double value) { return printf_string(printf_format, value); }

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  char buf[32];
  if (seconds < 60) {
    std::snprintf(buf, sizeof buf, "%.1fs", seconds);
  } else if (seconds < 3600) {
    int s = static_cast<int>(seconds);
    std::snprintf(buf, sizeof buf, "%dm%02ds", s / 60, s % 60);
  } else {
    int m = static_cast<int>(seconds / 60);
    std::snprintf(buf, sizeof buf, "%dh%02dm", m / 60, m % 60);
  }
  return buf;
}

std::string format_si(double value) {
  static const char* kPrefixes[] = {"", " k", " M", " G", " T"};
  int i = 0;
  while (std::fabs(value) >= 1000 && i < 4) {
    value /= 1000;
    ++i;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, value < 10 && i > 0 ? "%.2f%s" : "%.1f%s", value, kPrefixes[i]);
  return buf;
}

}  // namespace sensvla

// Numeric flags taken as text: commands that want "--steps abc" to be the
// same one-line BadInput as "--steps 0" (CLI11's own conversion error adds
// a second line) declare the flag as a string and parse it with these.
#pragma once

#include <cstdint>
#include <exception>
#include <string>

#include "core/error.h"

namespace sensvla::cli {

namespace detail {

// `fallback` when the flag was not given; BadInput naming the flag and
// `expected` unless `convert` (std::stoll or std::stod) reads the whole text.
template <class T, class Convert>
T whole_flag(const std::string& text, const char* flag, T fallback, const char* expected, Convert convert) {
  if (text.empty()) return fallback;
  size_t used = 0;
  T v{};
  try {
    v = static_cast<T>(convert(text, &used));
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || used == 0)
    throw_bad_input(std::string(flag) + ": expected " + expected + ", got '" + text + "'");
  return v;
}

}  // namespace detail

inline int64_t flag_int(const std::string& text, const char* flag, int64_t fallback) {
  return detail::whole_flag<int64_t>(text, flag, fallback, "an integer",
                                     [](const std::string& t, size_t* used) { return std::stoll(t, used); });
}

inline double flag_real(const std::string& text, const char* flag, double fallback) {
  return detail::whole_flag<double>(text, flag, fallback, "a number",
                                    [](const std::string& t, size_t* used) { return std::stod(t, used); });
}

// A seed: 0 when not given; BadInput unless a non-negative integer.
inline uint64_t flag_seed(const std::string& text, const char* flag) {
  const int64_t seed = flag_int(text, flag, 0);
  if (seed < 0) throw_bad_input(std::string(flag) + ": expected a non-negative integer, got " + text);
  return static_cast<uint64_t>(seed);
}

}  // namespace sensvla::cli

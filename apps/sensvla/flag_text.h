// Numeric flags taken as text: commands that want "--steps abc" to be the
// same one-line BadInput as "--steps 0" (CLI11's own conversion error adds
// a second line) declare the flag as a string and parse it with these.
#pragma once

#include <cstdint>
#include <exception>
#include <string>

#include "core/error.h"

namespace sensvla::cli {

// `fallback` when the flag was not given; BadInput naming the flag unless
// the whole text is an integer.
inline int64_t flag_int(const std::string& text, const char* flag, int64_t fallback) {
  if (text.empty()) return fallback;
  size_t used = 0;
  int64_t v = 0;
  try {
    v = std::stoll(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || used == 0) throw_bad_input(std::string(flag) + ": expected an integer, got '" + text + "'");
  return v;
}

// The same for a real number.
inline double flag_real(const std::string& text, const char* flag, double fallback) {
  if (text.empty()) return fallback;
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || used == 0) throw_bad_input(std::string(flag) + ": expected a number, got '" + text + "'");
  return v;
}

}  // namespace sensvla::cli

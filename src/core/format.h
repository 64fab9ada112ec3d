// Numbers as text, for reports, logs, progress lines and the labels of
// pictures: the one place the tree turns a number into a fixed, printf or
// human-scaled string. Torch-free.
#pragma once

#include <string>

namespace sensvla {

// "%.*f": `value` with `decimals` digits after the point, e.g. 0.123.
std::string format_fixed(double value, int decimals);
// `value` through a printf format holding exactly one double conversion,
// e.g. "%.2f S", "%g", "%+.1f %%".
std::string format_number(const char* printf_format, double value);
// "1h02m", "3m07s", "12.3s"
std::string format_duration(double seconds);
// "1.23 k", "45.6 M" style, for rates and counts.
std::string format_si(double value);

}  // namespace sensvla

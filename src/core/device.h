// The one parser for a `--device` argument, used by every command and by
// Policy::load, so that an unknown or unavailable device is refused the same
// way everywhere: a one-line BadInput (exit status 2) that names the option,
// the value and why, never LibTorch's multi-line trace.
#pragma once

#include <c10/core/Device.h>

#include <string>

namespace sensvla {

// Parses "cpu", "cuda" or "cuda:N" (and "auto" when `allow_auto`: CUDA
// device 0 when one is available, else the CPU). Throws BadInput naming
// `option` when the text is malformed, when CUDA is asked for and this
// LibTorch has no CUDA or the machine no device, or when N is out of range.
c10::Device parse_device(const std::string& text, const std::string& option = "--device", bool allow_auto = false);

}  // namespace sensvla

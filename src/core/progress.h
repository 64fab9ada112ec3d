// Progress reporting for long-running commands, on stderr.
//
// On a terminal: one self-overwriting bar with count, rate and ETA, redrawn at
// most 10 times a second. Otherwise (CI logs, pipes): a plain line every
// `plain_interval_s` seconds and one at the end. Quiet mode prints nothing.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "core/format.h"  // format_duration, format_si: the bar's figures
#include "core/timer.h"

namespace sensvla {

struct ProgressOptions {
  std::string unit = "it";
  bool quiet = false;
  double plain_interval_s = 5.0;
  // -1: detect from isatty(stderr); 0/1 force plain/terminal (for tests).
  int terminal = -1;
  std::FILE* out = nullptr;  // default stderr
};

class Progress {
 public:
  // total <= 0 means unknown: the bar shows count and rate, no ETA.
  Progress(std::string label, int64_t total, ProgressOptions options = {});
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(int64_t n = 1);
  void set(int64_t done);
  // Short text shown after the rate, e.g. "loss 0.123 lr 1e-5".
  void set_postfix(std::string text);
  void finish();

  int64_t done() const { return done_; }
  double rate() const;  // units per second so far

  // The rendered status text (no control characters), exposed for tests.
  std::string render() const;

 private:
  void maybe_draw(bool force);

  std::string label_;
  int64_t total_;
  ProgressOptions options_;
  bool terminal_;
  int64_t done_ = 0;
  std::string postfix_;
  Stopwatch watch_;
  double last_draw_ = -1e9;
  bool finished_ = false;
};

}  // namespace sensvla

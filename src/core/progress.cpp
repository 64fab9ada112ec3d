// Progress bar rendering; see progress.h.
#include "core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace sensvla {

Progress::Progress(std::string label, int64_t total, ProgressOptions options)
    : label_(std::move(label)), total_(total), options_(std::move(options)) {
  if (options_.out == nullptr) options_.out = stderr;
  terminal_ = options_.terminal >= 0 ? options_.terminal == 1 : isatty(fileno(options_.out)) == 1;
}

Progress::~Progress() { finish(); }

void Progress::advance(int64_t n) { set(done_ + n); }

void Progress::set(int64_t done) {
  done_ = done;
  maybe_draw(false);
}

void Progress::set_postfix(std::string text) { postfix_ = std::move(text); }

double Progress::rate() const {
  double elapsed = watch_.seconds();
  return elapsed > 0 ? static_cast<double>(done_) / elapsed : 0.0;
}

std::string Progress::render() const {
  std::string text = label_ + " ";
  double r = rate();
  if (total_ > 0) {
    double fraction = std::clamp(static_cast<double>(done_) / static_cast<double>(total_), 0.0, 1.0);
    if (terminal_) {
      const int width = 24;
      int filled = static_cast<int>(fraction * width);
      text += "[" + std::string(filled, '#') + std::string(width - filled, '.') + "] ";
    }
    char pct[16];
    std::snprintf(pct, sizeof pct, "%3.0f%% ", fraction * 100);
    text += pct + std::to_string(done_) + "/" + std::to_string(total_);
  } else {
    text += std::to_string(done_);
  }
  text += " " + options_.unit + " | " + format_si(r) + " " + options_.unit + "/s";
  text += " | elapsed " + format_duration(watch_.seconds());
  if (total_ > 0) {
    double eta = r > 0 ? static_cast<double>(std::max<int64_t>(total_ - done_, 0)) / r : -1;
    text += " | ETA " + format_duration(eta);
  }
  if (!postfix_.empty()) text += " | " + postfix_;
  return text;
}

void Progress::maybe_draw(bool force) {
  if (options_.quiet) return;
  double now = watch_.seconds();
  double interval = terminal_ ? 0.1 : options_.plain_interval_s;
  if (!force && now - last_draw_ < interval) return;
  last_draw_ = now;
  std::string line = render();
  if (terminal_) {
    std::fprintf(options_.out, "\r\033[K%s", line.c_str());
  } else {
    std::fprintf(options_.out, "%s\n", line.c_str());
  }
  std::fflush(options_.out);
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  maybe_draw(true);
  if (terminal_ && !options_.quiet) std::fputc('\n', options_.out);
}

}  // namespace sensvla

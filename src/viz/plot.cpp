// Line charts (see plot.h). Layout: title on top, y tick labels on the
// left, x tick labels and axis label below, legend in the top-right corner
// of the plotting area.
#include "viz/plot.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/format.h"

namespace sensvla::viz {

double ChartFrame::px(double x) const {
  return left + (x - x_min) / (x_max - x_min) * (right - left);
}

double ChartFrame::py(double y) const {
  if (log_y) {
    if (!(y > 0)) return std::numeric_limits<double>::quiet_NaN();
    y = std::log10(y);
  }
  return bottom - (y - y_min) / (y_max - y_min) * (bottom - top);
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {};
  if (hi < lo) std::swap(lo, hi);
  if (hi == lo) return {lo};
  const double raw = (hi - lo) / std::max(target, 1);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * magnitude;
    if (step >= raw) break;
  }
  std::vector<double> ticks;
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + step * 1e-9; t += step) {
    ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
  }
  return ticks;
}

std::string format_tick(double value, double step) {
  const double a = std::abs(step);
  if (a >= 1e5 || (a < 1e-3 && a > 0)) return format_number("%.0e", value);
  return format_fixed(value, a >= 1 ? 0 : int(std::ceil(-std::log10(a) - 1e-9)));
}

namespace {

constexpr int kPad = 8;

// Data range of one axis over every series, padded by 5 %.
void data_range(const Chart& chart, bool y_axis, double* lo, double* hi) {
  *lo = std::numeric_limits<double>::infinity();
  *hi = -*lo;
  for (const auto& s : chart.series)
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      double v = y_axis ? s.y[i] : s.x[i];
      if (y_axis && chart.y.log) {
        if (!(v > 0)) continue;
        v = std::log10(v);
      }
      if (!std::isfinite(v)) continue;
      *lo = std::min(*lo, v), *hi = std::max(*hi, v);
    }
  if (!std::isfinite(*lo)) *lo = 0, *hi = 1;
  if (*hi == *lo) *lo -= 0.5, *hi += 0.5;
  if (y_axis) {
    const double pad = 0.05 * (*hi - *lo);
    *lo -= pad, *hi += pad;
  }
}

}  // namespace

ChartFrame chart_frame(const Chart& chart, int x, int y, int width, int height) {
  ChartFrame f;
  f.log_y = chart.y.log;
  data_range(chart, false, &f.x_min, &f.x_max);
  data_range(chart, true, &f.y_min, &f.y_max);
  auto in_units = [&](double v) { return chart.y.log ? std::log10(std::max(v, 1e-300)) : v; };
  if (chart.x.min) f.x_min = *chart.x.min;
  if (chart.x.max) f.x_max = *chart.x.max;
  if (chart.y.min) f.y_min = in_units(*chart.y.min);
  if (chart.y.max) f.y_max = in_units(*chart.y.max);
  if (f.x_max <= f.x_min) f.x_max = f.x_min + 1;
  if (f.y_max <= f.y_min) f.y_max = f.y_min + 1;
  const int label_w = text_width("-0.0000") + kPad + (chart.y.label.empty() ? 0 : text_height() + kPad);
  f.left = x + kPad + label_w;
  f.right = x + width - kPad - 1;
  f.top = y + kPad + (chart.title.empty() ? 0 : text_height(2) + kPad);
  f.bottom = y + height - 1 - kPad - text_height() - kPad - (chart.x.label.empty() ? 0 : text_height() + kPad);
  f.right = std::max(f.right, f.left + 1);
  f.bottom = std::max(f.bottom, f.top + 1);
  return f;
}

namespace {

void draw_axes(Canvas& c, const Chart& chart, const ChartFrame& f, int x, int y, int height) {
  // Grid and tick labels.
  auto xt = nice_ticks(f.x_min, f.x_max, std::max(2, (f.right - f.left) / 90));
  for (double t : xt) {
    const int px = int(std::lround(f.px(t)));
    c.line(px, f.top, px, f.bottom, colors::kLightGrey);
    const std::string s = format_tick(t, xt.size() > 1 ? xt[1] - xt[0] : 1);
    c.text(px - text_width(s) / 2, f.bottom + kPad, s, colors::kBlack);
  }
  auto yt = nice_ticks(f.y_min, f.y_max, std::max(2, (f.bottom - f.top) / 60));
  for (double t : yt) {
    const int py = int(std::lround(f.bottom - (t - f.y_min) / (f.y_max - f.y_min) * (f.bottom - f.top)));
    c.line(f.left, py, f.right, py, colors::kLightGrey);
    if (chart.y.log && std::abs(t - std::round(t)) > 1e-9) continue;  // log axis: label decades only
    std::string s;
    if (chart.y.log) {
      s = format_number("%g", std::pow(10.0, std::round(t)));
    } else {
      s = format_tick(t, yt.size() > 1 ? yt[1] - yt[0] : 1);
    }
    c.text(f.left - kPad - text_width(s), py - text_height() / 2, s, colors::kBlack);
  }
  c.rect(f.left, f.top, f.right, f.bottom, colors::kBlack);
  if (!chart.title.empty()) c.text(f.left, y + kPad, chart.title, colors::kBlack, 2);
  if (!chart.x.label.empty())
    c.text((f.left + f.right - text_width(chart.x.label)) / 2, y + height - kPad - text_height(), chart.x.label,
           colors::kBlack);
  if (!chart.y.label.empty()) {
    // Vertical label: one character per line, top to bottom.
    int cy = (f.top + f.bottom) / 2 - int(chart.y.label.size()) * (text_height() + 1) / 2;
    for (char ch : chart.y.label) {
      c.text(x + kPad, cy, std::string(1, ch), colors::kBlack);
      cy += text_height() + 1;
    }
  }
}

void draw_legend(Canvas& c, const Chart& chart, const ChartFrame& f) {
  int widest = 0, named = 0;
  for (const auto& s : chart.series)
    if (!s.name.empty()) widest = std::max(widest, text_width(s.name)), ++named;
  if (named == 0) return;
  const int row = text_height() + 4;
  const int x1 = f.right - 4, x0 = x1 - widest - 26, y0 = f.top + 4;
  c.fill_rect(x0, y0, x1, y0 + named * row + 4, colors::kWhite);
  c.rect(x0, y0, x1, y0 + named * row + 4, colors::kGrey);
  int at = y0 + 4;
  for (const auto& s : chart.series) {
    if (s.name.empty()) continue;
    c.line(x0 + 4, at + text_height() / 2, x0 + 18, at + text_height() / 2, s.color, s.thickness);
    c.text(x0 + 22, at, s.name, colors::kBlack);
    at += row;
  }
}

}  // namespace

ChartFrame draw_chart(Canvas& c, const Chart& chart, int x, int y, int width, int height) {
  ChartFrame f = chart_frame(chart, x, y, width, height);
  draw_axes(c, chart, f, x, y, height);
  for (const auto& s : chart.series) {
    std::vector<double> xs, ys;
    auto flush = [&] {
      c.polyline(xs, ys, s.color, s.thickness);
      xs.clear(), ys.clear();
    };
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      const double px = f.px(s.x[i]), py = f.py(s.y[i]);
      if (!std::isfinite(px) || !std::isfinite(py)) {
        flush();
        continue;
      }
      // Clip to the plotting area by clamping (lines leave through the border).
      xs.push_back(std::clamp(px, double(f.left), double(f.right)));
      ys.push_back(std::clamp(py, double(f.top), double(f.bottom)));
      if (s.markers) c.disc(xs.back(), ys.back(), s.thickness + 1, s.color);
    }
    flush();
  }
  draw_legend(c, chart, f);
  return f;
}

void save_chart_png(const Chart& chart, const std::string& path, int width, int height) {
  Canvas canvas(width, height);
  draw_chart(canvas, chart, 0, 0, width, height);
  canvas.save_png(path);
}

}  // namespace sensvla::viz

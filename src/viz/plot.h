// Line charts for the tools' pictures: the trainer's loss curves, the
// evaluator's prediction-vs-truth traces and per-horizon errors. A chart
// has a title, two axes (linear, or logarithmic y for losses) with 1-2-5
// ticks, a legend, and any number of series; it renders into a region of a
// Canvas so several charts can share one PNG. Torch-free.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "viz/canvas.h"

namespace sensvla::viz {

struct Series {
  std::string name;
  std::vector<double> x, y;  // same length; non-finite points break the line
  Color color = colors::kBlue;
  int thickness = 2;
  bool markers = false;      // a dot at every point
};

struct Axis {
  std::string label;
  bool log = false;                  // y only: log10 scale (non-positive values skipped)
  std::optional<double> min, max;    // default: the data's range, padded
};

struct Chart {
  std::string title;
  Axis x, y;
  std::vector<Series> series;
};

// Where data coordinates land inside the plotting area of a rendered chart.
struct ChartFrame {
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;  // y in log10 units when log
  bool log_y = false;
  int left = 0, right = 1, top = 0, bottom = 1;       // plotting area, pixels
  double px(double x) const;
  double py(double y) const;  // NaN for y <= 0 on a log axis
};

// Ticks at multiples of 1, 2 or 5 x 10^k covering [lo, hi], about `target` of them.
std::vector<double> nice_ticks(double lo, double hi, int target = 5);
std::string format_tick(double value, double step);

// Computes the frame for a region of size (width, height) at (x, y).
ChartFrame chart_frame(const Chart& chart, int x, int y, int width, int height);
// Draws the chart into the region; returns its frame.
ChartFrame draw_chart(Canvas& canvas, const Chart& chart, int x, int y, int width, int height);
// A chart alone as a PNG file (atomic).
void save_chart_png(const Chart& chart, const std::string& path, int width = 900, int height = 520);

}  // namespace sensvla::viz

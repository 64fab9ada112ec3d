// RGB canvas drawing (see canvas.h).
#include "viz/canvas.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "viz/font5x7.h"

namespace sensvla::viz {

Canvas::Canvas(int width, int height, Color background) {
  if (width <= 0 || height <= 0 || int64_t(width) * height > (int64_t(1) << 26))
    throw_internal("Canvas: bad size " + std::to_string(width) + "x" + std::to_string(height));
  image_.width = width;
  image_.height = height;
  image_.pixels.resize(size_t(width) * height * 3);
  for (size_t i = 0; i < image_.pixels.size(); i += 3) {
    image_.pixels[i] = background.r;
    image_.pixels[i + 1] = background.g;
    image_.pixels[i + 2] = background.b;
  }
}

Color Canvas::pixel(int x, int y) const {
  if (x < 0 || y < 0 || x >= width() || y >= height()) return {};
  const uint8_t* p = &image_.pixels[(size_t(y) * width() + x) * 3];
  return {p[0], p[1], p[2]};
}

void Canvas::set(int x, int y, Color c) {
  if (x < 0 || y < 0 || x >= width() || y >= height()) return;
  uint8_t* p = &image_.pixels[(size_t(y) * width() + x) * 3];
  p[0] = c.r;
  p[1] = c.g;
  p[2] = c.b;
}

void Canvas::fill_rect(int x0, int y0, int x1, int y1, Color c) {
  if (x0 > x1) std::swap(x0, x1);
  if (y0 > y1) std::swap(y0, y1);
  x0 = std::max(x0, 0), y0 = std::max(y0, 0);
  x1 = std::min(x1, width() - 1), y1 = std::min(y1, height() - 1);
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) set(x, y, c);
}

void Canvas::rect(int x0, int y0, int x1, int y1, Color c) {
  line(x0, y0, x1, y0, c);
  line(x1, y0, x1, y1, c);
  line(x1, y1, x0, y1, c);
  line(x0, y1, x0, y0, c);
}

void Canvas::line(double fx0, double fy0, double fx1, double fy1, Color c, int thickness) {
  if (!std::isfinite(fx0) || !std::isfinite(fy0) || !std::isfinite(fx1) || !std::isfinite(fy1)) return;
  // Clamp far-away endpoints so a wild data point cannot make the loop long.
  auto clamp = [](double v, int n) { return int(std::lround(std::clamp(v, -4.0 * n, 5.0 * n))); };
  int x0 = clamp(fx0, width()), y0 = clamp(fy0, height()), x1 = clamp(fx1, width()), y1 = clamp(fy1, height());
  const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
  const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  const int lo = -(thickness - 1) / 2, hi = thickness / 2;
  int err = dx + dy;
  while (true) {
    if (thickness <= 1) {
      set(x0, y0, c);
    } else {
      fill_rect(x0 + lo, y0 + lo, x0 + hi, y0 + hi, c);
    }
    if (x0 == x1 && y0 == y1) break;
    const int e2 = 2 * err;
    if (e2 >= dy) err += dy, x0 += sx;
    if (e2 <= dx) err += dx, y0 += sy;
  }
}

void Canvas::polyline(const std::vector<double>& xs, const std::vector<double>& ys, Color c, int thickness) {
  for (size_t i = 1; i < std::min(xs.size(), ys.size()); ++i) line(xs[i - 1], ys[i - 1], xs[i], ys[i], c, thickness);
  if (xs.size() == 1 && ys.size() == 1) disc(xs[0], ys[0], thickness, c);
}

void Canvas::disc(double cx, double cy, double radius, Color c) {
  if (!std::isfinite(cx) || !std::isfinite(cy)) return;
  const int r = int(std::ceil(radius));
  const int x = int(std::lround(cx)), y = int(std::lround(cy));
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      if (dx * dx + dy * dy <= radius * radius + 0.25) set(x + dx, y + dy, c);
}

int text_width(const std::string& s, int scale) {
  return s.empty() ? 0 : (int(s.size()) * kGlyphAdvance - 1) * scale;
}
int text_height(int scale) { return kGlyphHeight * scale; }

int Canvas::text(int x, int y, const std::string& s, Color c, int scale) {
  int at = x;
  for (char ch : s) {
    const uint8_t* rows = glyph(ch);
    for (int row = 0; row < kGlyphHeight; ++row)
      for (int col = 0; col < kGlyphWidth; ++col) {
        // A character without a glyph draws as an outlined box.
        const bool on = rows != nullptr ? (rows[row] >> (kGlyphWidth - 1 - col)) & 1
                                        : (row == 0 || row == kGlyphHeight - 1 || col == 0 || col == kGlyphWidth - 1);
        if (on) fill_rect(at + col * scale, y + row * scale, at + (col + 1) * scale - 1, y + (row + 1) * scale - 1, c);
      }
    at += kGlyphAdvance * scale;
  }
  return text_width(s, scale);
}

void Canvas::blit(const io::RgbImage& src, int x, int y) {
  for (int r = 0; r < src.height; ++r)
    for (int col = 0; col < src.width; ++col) {
      const uint8_t* p = &src.pixels[(size_t(r) * src.width + col) * 3];
      set(x + col, y + r, {p[0], p[1], p[2]});
    }
}

void Canvas::save_png(const std::string& path) const { io::write_png(path, image_); }

}  // namespace sensvla::viz

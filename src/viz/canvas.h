// An RGB raster canvas for the pictures the tools write (loss curves,
// prediction plots, BEV views): pixels, rectangles, anti-aliasing-free lines
// and polylines, filled circles and 5x7 bitmap text, clipped to the canvas.
// Coordinates are pixels, x right, y down, origin at the top-left pixel.
// Torch-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "io/image_codec.h"

namespace sensvla::viz {

struct Color {
  uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Color& o) const { return r == o.r && g == o.g && b == o.b; }
};

namespace colors {
constexpr Color kWhite{255, 255, 255}, kBlack{0, 0, 0}, kGrey{128, 128, 128}, kLightGrey{220, 220, 220};
constexpr Color kRed{214, 39, 40}, kGreen{44, 160, 44}, kBlue{31, 119, 180}, kOrange{255, 127, 14};
}  // namespace colors

class Canvas {
 public:
  Canvas(int width, int height, Color background = colors::kWhite);

  int width() const { return image_.width; }
  int height() const { return image_.height; }
  const io::RgbImage& image() const { return image_; }
  io::RgbImage& image() { return image_; }

  Color pixel(int x, int y) const;  // (0, 0, 0) outside
  void set(int x, int y, Color c);   // ignored outside
  void fill_rect(int x0, int y0, int x1, int y1, Color c);  // inclusive corners, any order
  void rect(int x0, int y0, int x1, int y1, Color c);       // outline
  // Bresenham line of the given thickness (square pen), both ends included.
  void line(double x0, double y0, double x1, double y1, Color c, int thickness = 1);
  void polyline(const std::vector<double>& xs, const std::vector<double>& ys, Color c, int thickness = 1);
  void disc(double cx, double cy, double radius, Color c);
  // Text with its top-left corner at (x, y); `scale` multiplies the glyph
  // size. Returns the width drawn in pixels.
  int text(int x, int y, const std::string& s, Color c, int scale = 1);
  // Pastes `src` with its top-left corner at (x, y), clipped.
  void blit(const io::RgbImage& src, int x, int y);

  void save_png(const std::string& path) const;

 private:
  io::RgbImage image_;
};

// Pixel width of `s` drawn at `scale`.
int text_width(const std::string& s, int scale = 1);
int text_height(int scale = 1);

}  // namespace sensvla::viz

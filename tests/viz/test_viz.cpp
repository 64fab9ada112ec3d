// Canvas drawing, the bitmap font, tick choice and chart coordinate
// mapping: a data point must land on the pixel the frame computes, and the
// written PNG must decode to the canvas.
#include <gtest/gtest.h>

#include <cmath>

#include "io/image_codec.h"
#include "test_util.h"
#include "viz/canvas.h"
#include "viz/font5x7.h"
#include "viz/plot.h"

namespace sensvla::viz {
namespace {

int count(const Canvas& c, Color col) {
  int n = 0;
  for (int y = 0; y < c.height(); ++y)
    for (int x = 0; x < c.width(); ++x) n += c.pixel(x, y) == col;
  return n;
}

TEST(Canvas, LinesIncludeBothEndsAndClip) {
  Canvas c(20, 10, colors::kWhite);
  c.line(0, 0, 9, 9, colors::kRed);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(c.pixel(i, i), colors::kRed) << i;
  EXPECT_EQ(count(c, colors::kRed), 10);
  c.line(-100, 5, 1000, 5, colors::kBlue);  // far outside: clipped, no hang
  EXPECT_EQ(c.pixel(0, 5), colors::kBlue);
  EXPECT_EQ(c.pixel(19, 5), colors::kBlue);
  c.line(NAN, 0, 3, 3, colors::kGreen);  // non-finite: nothing
  EXPECT_EQ(count(c, colors::kGreen), 0);
  c.fill_rect(15, 8, 30, 30, colors::kGreen);
  EXPECT_EQ(count(c, colors::kGreen), 5 * 2);
}

TEST(Canvas, TextUsesTheGlyphBits) {
  Canvas c(40, 10, colors::kWhite);
  int w = c.text(1, 1, "1-", colors::kBlack);
  EXPECT_EQ(w, 2 * kGlyphAdvance - 1);
  // '1' has its stem in column 2 on rows 2..5 and a full foot on row 6.
  for (int row = 2; row <= 5; ++row) EXPECT_EQ(c.pixel(1 + 2, 1 + row), colors::kBlack);
  for (int col = 1; col <= 3; ++col) EXPECT_EQ(c.pixel(1 + col, 1 + 6), colors::kBlack);
  // '-' is one full row at row 3.
  for (int col = 0; col < 5; ++col) EXPECT_EQ(c.pixel(1 + kGlyphAdvance + col, 1 + 3), colors::kBlack);
  EXPECT_EQ(c.pixel(1 + kGlyphAdvance, 1 + 2), colors::kWhite);
  // Lower case draws as upper case.
  Canvas a(10, 10), b(10, 10);
  a.text(0, 0, "k", colors::kBlack);
  b.text(0, 0, "K", colors::kBlack);
  EXPECT_EQ(a.image().pixels, b.image().pixels);
  // Every printable character has a glyph.
  for (int ch = 32; ch < 127; ++ch) EXPECT_NE(glyph(char(ch)), nullptr) << ch;
}

TEST(Plot, NiceTicksAreOneTwoFive) {
  auto unit = nice_ticks(0, 1, 5);
  ASSERT_EQ(unit.size(), 6u);
  for (size_t i = 0; i < unit.size(); ++i) EXPECT_NEAR(unit[i], 0.2 * double(i), 1e-12);
  auto t = nice_ticks(-3.3, 17.1, 5);  // raw step 4.08 -> 5
  ASSERT_FALSE(t.empty());
  const double step = t[1] - t[0];
  EXPECT_DOUBLE_EQ(step, 5.0);
  EXPECT_DOUBLE_EQ(t.front(), 0.0);  // -3.3 rounds up to the first multiple of 5
  EXPECT_GE(t.front(), -3.3);
  EXPECT_LE(t.back(), 17.1);
  EXPECT_EQ(format_tick(0.25, 0.05), "0.25");
  EXPECT_EQ(format_tick(1500, 500), "1500");
}

TEST(Plot, DataPointsLandOnTheirFramePixels) {
  Chart chart;
  chart.title = "loss";
  chart.x.label = "step";
  chart.y.label = "z";
  chart.series.push_back({"train", {0, 10, 20}, {1.0, 3.0, 2.0}, colors::kRed, 1, true});
  Canvas c(400, 300);
  ChartFrame f = draw_chart(c, chart, 0, 0, 400, 300);
  EXPECT_GT(f.right - f.left, 200);
  for (size_t i = 0; i < 3; ++i) {
    const int px = int(std::lround(f.px(chart.series[0].x[i])));
    const int py = int(std::lround(f.py(chart.series[0].y[i])));
    EXPECT_EQ(c.pixel(px, py), colors::kRed) << i;
  }
  // The x range is the data's; the y range is padded so extremes are inside.
  EXPECT_DOUBLE_EQ(f.px(0), f.left);
  EXPECT_DOUBLE_EQ(f.px(20), f.right);
  EXPECT_GT(f.py(3.0), f.top);
  EXPECT_LT(f.py(1.0), f.bottom);
}

TEST(Plot, LogAxisSkipsNonPositiveValues) {
  Chart chart;
  chart.y.log = true;
  chart.series.push_back({"", {0, 1, 2, 3}, {1.0, 0.1, -1.0, 0.01}, colors::kBlue, 1, false});
  Canvas c(300, 200);
  ChartFrame f = draw_chart(c, chart, 0, 0, 300, 200);
  EXPECT_TRUE(std::isnan(f.py(-1.0)));
  EXPECT_NEAR(f.py(0.1), (f.py(1.0) + f.py(0.01)) / 2, 1e-9);  // equal spacing per decade
}

TEST(Plot, SavedPngDecodesToTheCanvas) {
  sensvla::testing::TempDir dir;
  Chart chart;
  chart.series.push_back({"a", {0, 1}, {0, 1}, colors::kGreen, 2, false});
  const std::string path = dir.path() + "/chart.png";
  save_chart_png(chart, path, 320, 200);
  auto bytes = sensvla::testing::read_bytes(path);
  auto image = io::decode_png(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), path);
  Canvas c(320, 200);
  draw_chart(c, chart, 0, 0, 320, 200);
  EXPECT_EQ(image.pixels, c.image().pixels);
}

}  // namespace
}  // namespace sensvla::viz

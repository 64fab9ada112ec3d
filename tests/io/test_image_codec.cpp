// JPEG/PNG codecs: lossless PNG round trips, JPEG quality on a smooth image
// (PSNR), grey JPEGs expanding to RGB, and damaged streams failing with a
// message that names where they came from.
#include <gtest/gtest.h>

#include <turbojpeg.h>

#include <cmath>
#include <cstring>
#include <thread>

#include "core/error.h"
#include "io/image_codec.h"
#include "test_util.h"

namespace sensvla::io {
namespace {

using sensvla::testing::error_of;

RgbImage gradient(int width, int height) {
  RgbImage image{width, height, std::vector<uint8_t>(size_t(width) * height * 3)};
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      uint8_t* p = &image.pixels[(size_t(y) * width + x) * 3];
      p[0] = uint8_t(255 * x / (width - 1));
      p[1] = uint8_t(255 * y / (height - 1));
      p[2] = uint8_t(128 + 100 * std::sin(0.05 * (x + y)));
    }
  return image;
}

double psnr(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  double se = 0;
  for (size_t i = 0; i < a.size(); ++i) se += double(int(a[i]) - int(b[i])) * (int(a[i]) - int(b[i]));
  double mse = se / double(a.size());
  return 10 * std::log10(255.0 * 255.0 / std::max(mse, 1e-12));
}

TEST(ImageCodec, PngRoundTripIsExact) {
  auto image = gradient(37, 23);  // odd sizes: no row padding assumptions
  image.pixels[5] = 0;
  auto bytes = encode_png(image.pixels.data(), image.width, image.height);
  ASSERT_GE(bytes.size(), 8u);
  EXPECT_EQ(0, std::memcmp(bytes.data(), "\x89PNG\r\n\x1a\n", 8));
  auto back = decode_png(bytes.data(), bytes.size(), "mem");
  EXPECT_EQ(back.width, 37);
  EXPECT_EQ(back.height, 23);
  EXPECT_EQ(back.pixels, image.pixels);
}

TEST(ImageCodec, WritePngIsAtomicFile) {
  sensvla::testing::TempDir dir;
  auto image = gradient(16, 8);
  std::string path = dir.path() + "/out.png";
  write_png(path, image);
  auto bytes = sensvla::testing::read_bytes(path);
  auto back = decode_png(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), path);
  EXPECT_EQ(back.pixels, image.pixels);
  // A directory that does not exist: an error naming it, no file left.
  EXPECT_THROW(write_png(dir.path() + "/missing/out.png", image), Error);
}

TEST(ImageCodec, JpegRoundTripKeepsSmoothImages) {
  auto image = gradient(160, 120);
  auto bytes = encode_jpeg(image.pixels.data(), image.width, image.height, 95);
  EXPECT_LT(bytes.size(), image.pixels.size() / 4);  // it does compress
  int w = 0, h = 0;
  jpeg_dimensions(bytes.data(), bytes.size(), "mem", &w, &h);
  EXPECT_EQ(w, 160);
  EXPECT_EQ(h, 120);
  auto back = decode_jpeg(bytes.data(), bytes.size(), "mem");
  ASSERT_EQ(back.pixels.size(), image.pixels.size());
  EXPECT_GT(psnr(back.pixels, image.pixels), 35.0);
  // Lower quality: smaller and worse, but still recognisable.
  auto low = encode_jpeg(image.pixels.data(), image.width, image.height, 30);
  EXPECT_LT(low.size(), bytes.size());
  EXPECT_GT(psnr(decode_jpeg(low.data(), low.size(), "mem").pixels, image.pixels), 25.0);
}

TEST(ImageCodec, DecodeIntoReusesBuffer) {
  auto image = gradient(64, 48);
  auto bytes = encode_jpeg(image.pixels.data(), 64, 48, 90);
  RgbImage into;
  decode_jpeg_into(bytes.data(), bytes.size(), "mem", &into);
  const uint8_t* buffer = into.pixels.data();
  decode_jpeg_into(bytes.data(), bytes.size(), "mem", &into);
  EXPECT_EQ(into.pixels.data(), buffer);
}

TEST(ImageCodec, GreyJpegExpandsToRgb) {
  std::vector<uint8_t> grey(32 * 16);
  for (size_t i = 0; i < grey.size(); ++i) grey[i] = uint8_t(i % 32 * 8);
  tjhandle h = tjInitCompress();
  unsigned char* out = nullptr;
  unsigned long size = 0;
  ASSERT_EQ(0, tjCompress2(h, grey.data(), 32, 32, 16, TJPF_GRAY, &out, &size, TJSAMP_GRAY, 100, 0));
  tjDestroy(h);
  auto rgb = decode_jpeg(out, size, "grey");
  tjFree(out);
  ASSERT_EQ(rgb.pixels.size(), 32u * 16 * 3);
  for (size_t i = 0; i < grey.size(); ++i) {
    EXPECT_NEAR(rgb.pixels[3 * i], grey[i], 3);
    EXPECT_EQ(rgb.pixels[3 * i], rgb.pixels[3 * i + 1]);
    EXPECT_EQ(rgb.pixels[3 * i], rgb.pixels[3 * i + 2]);
  }
}

TEST(ImageCodec, DamagedJpegFailsNamingWhere) {
  auto image = gradient(64, 48);
  auto bytes = encode_jpeg(image.pixels.data(), 64, 48, 90);
  std::vector<uint8_t> garbage = {1, 2, 3, 4, 5};
  auto e = error_of([&] { decode_jpeg(garbage.data(), garbage.size(), "cam.mcap: /front @ 1234"); });
  EXPECT_NE(e.find("cam.mcap: /front @ 1234: not a JPEG"), std::string::npos) << e;
  std::vector<uint8_t> truncated(bytes.begin(), bytes.begin() + bytes.size() / 2);
  e = error_of([&] { decode_jpeg(truncated.data(), truncated.size(), "f.mcap @ 99"); });
  EXPECT_EQ(e.rfind("f.mcap @ 99: ", 0), 0u) << e;
  std::vector<uint8_t> header_only(bytes.begin(), bytes.begin() + 20);
  EXPECT_THROW(decode_jpeg(header_only.data(), header_only.size(), "x"), Error);
}

TEST(ImageCodec, DamagedPngFailsNamingWhere) {
  auto image = gradient(20, 10);
  auto bytes = encode_png(image.pixels.data(), 20, 10);
  std::vector<uint8_t> truncated(bytes.begin(), bytes.begin() + bytes.size() - 30);
  auto e = error_of([&] { decode_png(truncated.data(), truncated.size(), "pic.png"); });
  EXPECT_EQ(e.rfind("pic.png: ", 0), 0u) << e;
  std::vector<uint8_t> garbage(100, 7);
  EXPECT_THROW(decode_png(garbage.data(), garbage.size(), "g"), Error);
}

TEST(ImageCodec, EncodesFromManyThreads) {
  auto image = gradient(64, 48);
  auto expected = encode_jpeg(image.pixels.data(), 64, 48, 80);
  std::vector<std::thread> threads;
  std::vector<int> same(4, 0);
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < 20; ++i) same[t] += encode_jpeg(image.pixels.data(), 64, 48, 80) == expected;
    });
  for (auto& t : threads) t.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(same[t], 20);
}

}  // namespace
}  // namespace sensvla::io

// JPEG and PNG codecs (see image_codec.h). libjpeg-turbo's TurboJPEG API
// keeps its state in a handle; creating one costs more than encoding a small
// frame, so each thread keeps one compressor and one decompressor. libpng's
// simplified API reports errors through the png_image struct instead of
// longjmp, which keeps C++ destructors safe.
#include "io/image_codec.h"

#include <png.h>
#include <turbojpeg.h>

#include <cstring>
#include <memory>
#include <string>

#include "core/atomic_file.h"
#include "core/error.h"

namespace sensvla::io {
namespace {

struct TjHandle {
  tjhandle handle = nullptr;
  explicit TjHandle(bool compress) : handle(compress ? tjInitCompress() : tjInitDecompress()) {
    if (handle == nullptr) throw_internal(std::string("libjpeg-turbo: cannot create a handle: ") + tjGetErrorStr());
  }
  ~TjHandle() {
    if (handle != nullptr) tjDestroy(handle);
  }
  TjHandle(const TjHandle&) = delete;
  TjHandle& operator=(const TjHandle&) = delete;
};

tjhandle thread_compressor() {
  thread_local TjHandle h(true);
  return h.handle;
}

tjhandle thread_decompressor() {
  thread_local TjHandle h(false);
  return h.handle;
}

void check_rgb_args(const uint8_t* rgb, int width, int height, const char* what) {
  if (rgb == nullptr || width <= 0 || height <= 0)
    throw_internal(std::string(what) + ": expected a non-empty RGB image, got " + std::to_string(width) + "x" +
                   std::to_string(height));
}

// Largest frame we accept from a file: bounds the allocation a corrupt
// header can ask for (64 Mpixel is far beyond any camera here).
constexpr int64_t kMaxPixels = int64_t(1) << 26;

void check_decoded_size(int64_t width, int64_t height, const std::string& where, const char* format) {
  if (width <= 0 || height <= 0 || width * height > kMaxPixels)
    throw_bad_input(where + ": " + format + " header gives " + std::to_string(width) + "x" + std::to_string(height) +
                    " pixels; expected 1.." + std::to_string(kMaxPixels) + " pixels");
}

}  // namespace

std::vector<uint8_t> encode_jpeg(const uint8_t* rgb, int width, int height, int quality) {
  check_rgb_args(rgb, width, height, "encode_jpeg");
  if (quality < 1 || quality > 100) throw_internal("encode_jpeg: quality must be 1..100, got " + std::to_string(quality));
  tjhandle h = thread_compressor();
  unsigned char* out = nullptr;
  unsigned long size = 0;
  if (tjCompress2(h, rgb, width, 3 * width, height, TJPF_RGB, &out, &size, TJSAMP_420, quality, TJFLAG_FASTDCT) != 0) {
    std::string message = tjGetErrorStr2(h);
    tjFree(out);
    throw_internal("encode_jpeg: " + message);
  }
  std::vector<uint8_t> bytes(out, out + size);
  tjFree(out);
  return bytes;
}

void jpeg_dimensions(const uint8_t* data, size_t size, const std::string& where, int* width, int* height) {
  if (data == nullptr || size < 4 || data[0] != 0xFF || data[1] != 0xD8)
    throw_bad_input(where + ": not a JPEG stream (expected the SOI marker FF D8 at byte 0)");
  tjhandle h = thread_decompressor();
  int subsampling = 0, colorspace = 0;
  if (tjDecompressHeader3(h, data, static_cast<unsigned long>(size), width, height, &subsampling, &colorspace) != 0)
    throw_bad_input(where + ": corrupt JPEG header: " + tjGetErrorStr2(h));
  check_decoded_size(*width, *height, where, "JPEG");
}

void decode_jpeg_into(const uint8_t* data, size_t size, const std::string& where, RgbImage* into) {
  int width = 0, height = 0;
  jpeg_dimensions(data, size, where, &width, &height);
  into->pixels.resize(static_cast<size_t>(width) * height * 3);
  tjhandle h = thread_decompressor();
  // TJFLAG_STOPONWARNING: a truncated or damaged stream is an error, not a
  // grey lower half.
  if (tjDecompress2(h, data, static_cast<unsigned long>(size), into->pixels.data(), width, 3 * width, height, TJPF_RGB,
                    TJFLAG_STOPONWARNING) != 0) {
    into->width = into->height = 0;
    into->pixels.clear();
    throw_bad_input(where + ": corrupt JPEG data (" + std::to_string(width) + "x" + std::to_string(height) +
                    "): " + tjGetErrorStr2(h));
  }
  into->width = width;
  into->height = height;
}

RgbImage decode_jpeg(const uint8_t* data, size_t size, const std::string& where) {
  RgbImage image;
  decode_jpeg_into(data, size, where, &image);
  return image;
}

std::vector<uint8_t> encode_png(const uint8_t* rgb, int width, int height) {
  check_rgb_args(rgb, width, height, "encode_png");
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  image.width = static_cast<png_uint_32>(width);
  image.height = static_cast<png_uint_32>(height);
  image.format = PNG_FORMAT_RGB;
  png_alloc_size_t size = 0;
  // First call sizes the buffer, second fills it.
  if (!png_image_write_to_memory(&image, nullptr, &size, 0, rgb, 3 * width, nullptr))
    throw_internal(std::string("encode_png: ") + image.message);
  std::vector<uint8_t> bytes(size);
  if (!png_image_write_to_memory(&image, bytes.data(), &size, 0, rgb, 3 * width, nullptr))
    throw_internal(std::string("encode_png: ") + image.message);
  bytes.resize(size);
  return bytes;
}

void write_png(const std::string& path, const uint8_t* rgb, int width, int height) {
  auto bytes = encode_png(rgb, width, height);
  AtomicFile file(path);
  file.write(bytes.data(), bytes.size());
  file.commit();
}

RgbImage decode_png(const uint8_t* data, size_t size, const std::string& where) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&image, data, size))
    throw_bad_input(where + ": not a readable PNG: " + image.message);
  check_decoded_size(image.width, image.height, where, "PNG");
  image.format = PNG_FORMAT_RGB;
  RgbImage out;
  out.width = static_cast<int>(image.width);
  out.height = static_cast<int>(image.height);
  out.pixels.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, out.pixels.data(), 0, nullptr)) {
    std::string message = image.message;
    png_image_free(&image);
    throw_bad_input(where + ": corrupt PNG data: " + message);
  }
  return out;
}

}  // namespace sensvla::io

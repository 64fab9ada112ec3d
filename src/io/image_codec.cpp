// JPEG and PNG codecs (see image_codec.h). libjpeg-turbo's TurboJPEG API
// keeps its state in a handle; creating one costs more than encoding a small
// frame, so each thread keeps one compressor and one decompressor. PNG is
// written with libpng's simplified API (errors in the png_image struct) and
// read with its full API (to keep the stored samples as they are), whose
// longjmp errors land in a frame that holds no C++ objects.
#include "io/image_codec.h"

#include <png.h>
#include <turbojpeg.h>

#include <csetjmp>
#include <cstdio>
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

int jpeg_exif_orientation(const uint8_t* data, size_t size) {
  // Markers from SOI up to SOS; each segment: FF xx, a big-endian length
  // that counts itself. The orientation is tag 0x0112 (a SHORT) of IFD0 of
  // the TIFF structure after "Exif\0\0" in an APP1 (FF E1) segment.
  auto u16 = [](const uint8_t* p, bool le) { return le ? p[0] | p[1] << 8 : p[0] << 8 | p[1]; };
  auto u32 = [](const uint8_t* p, bool le) {
    return le ? uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24
              : uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | uint32_t(p[3]);
  };
  if (size < 4 || data[0] != 0xFF || data[1] != 0xD8) return 1;
  size_t at = 2;
  while (at + 4 <= size && data[at] == 0xFF) {
    const uint8_t marker = data[at + 1];
    if (marker == 0xDA || marker == 0xD9) break;  // start of scan / end of image
    const size_t length = u16(data + at + 2, false);
    if (length < 2 || at + 2 + length > size) break;
    const uint8_t* seg = data + at + 4;
    const size_t n = length - 2;
    if (marker == 0xE1 && n >= 14 && std::memcmp(seg, "Exif\0\0", 6) == 0) {
      const uint8_t* tiff = seg + 6;
      const size_t tn = n - 6;
      const bool le = tiff[0] == 'I' && tiff[1] == 'I';
      if (!le && !(tiff[0] == 'M' && tiff[1] == 'M')) return 1;
      const uint32_t ifd = u32(tiff + 4, le);
      if (ifd + 2 > tn) return 1;
      const int entries = u16(tiff + ifd, le);
      for (int i = 0; i < entries; ++i) {
        const size_t e = ifd + 2 + size_t(i) * 12;
        if (e + 12 > tn) return 1;
        if (u16(tiff + e, le) == 0x0112 && u16(tiff + e + 2, le) == 3) {
          const int value = u16(tiff + e + 8, le);
          return value >= 1 && value <= 8 ? value : 1;
        }
      }
      return 1;
    }
    at += 2 + length;
  }
  return 1;
}

void apply_exif_orientation(int orientation, RgbImage* image) {
  if (orientation < 2 || orientation > 8) return;
  const int w = image->width, h = image->height;
  const bool swap = orientation >= 5;  // 5..8 exchange width and height
  const int ow = swap ? h : w, oh = swap ? w : h;
  std::vector<uint8_t> out(image->pixels.size());
  for (int y = 0; y < oh; ++y)
    for (int x = 0; x < ow; ++x) {
      int sx = x, sy = y;  // the source pixel of output (x, y)
      switch (orientation) {
        case 2: sx = w - 1 - x; break;
        case 3: sx = w - 1 - x; sy = h - 1 - y; break;
        case 4: sy = h - 1 - y; break;
        case 5: sx = y; sy = x; break;
        case 6: sx = y; sy = h - 1 - x; break;
        case 7: sx = w - 1 - y; sy = h - 1 - x; break;
        case 8: sx = w - 1 - y; sy = x; break;
      }
      std::memcpy(&out[(size_t(y) * ow + x) * 3], &image->pixels[(size_t(sy) * w + sx) * 3], 3);
    }
  image->pixels.swap(out);
  image->width = ow;
  image->height = oh;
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

namespace {

// libpng's full read API, fed from memory; errors longjmp back to
// read_png_rows, which holds no C++ object that needs a destructor.
struct PngSource {
  const uint8_t* data;
  size_t size;
  size_t at;
  char message[200];
};

void png_read_memory(png_structp png, png_bytep out, png_size_t n) {
  auto* src = static_cast<PngSource*>(png_get_io_ptr(png));
  if (n > src->size - src->at) png_error(png, "unexpected end of data");
  std::memcpy(out, src->data + src->at, n);
  src->at += n;
}

void png_on_error(png_structp png, png_const_charp message) {
  auto* src = static_cast<PngSource*>(png_get_error_ptr(png));
  std::snprintf(src->message, sizeof src->message, "%s", message);
  png_longjmp(png, 1);
}

void png_on_warning(png_structp, png_const_charp) {}

// Reads the header and sets the transforms; false with src->message set.
bool read_png_header(PngSource* src, png_structp png, png_infop info) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_read_fn(png, src, png_read_memory);
  png_read_info(png, info);
  // Samples as stored: palettes and low bit depths expanded, 16-bit samples
  // cut to their high byte, alpha dropped (not composited), grey replicated.
  // No png_set_gamma: gAMA / cHRM / iCCP / sRGB chunks change nothing.
  png_set_expand(png);
  png_set_strip_16(png);
  png_set_strip_alpha(png);
  png_set_gray_to_rgb(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  return true;
}

// Decodes every row into `rows` (3 * width bytes each); false with the
// message in the PngSource.
bool read_png_pixels(png_structp png, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_image(png, rows);
  png_read_end(png, nullptr);
  return true;
}

}  // namespace

// The pixels PIL's Image.open(...).convert("RGB") and torchvision's
// decode_image(mode=RGB) give (what transformers' image processors see), so
// that preprocessing matches theirs bit for bit. libpng's simplified API
// would composite alpha onto black and gamma-correct by the gAMA chunk.
RgbImage decode_png(const uint8_t* data, size_t size, const std::string& where) {
  if (size < 8 || png_sig_cmp(data, 0, 8) != 0) throw_bad_input(where + ": not a readable PNG: no PNG signature");
  PngSource src{data, size, 0, ""};
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &src, png_on_error, png_on_warning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    throw_internal("libpng: cannot create a read struct");
  }
  // The header first, so that a huge declared size fails before any allocation.
  auto fail = [&](const std::string& message) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw_bad_input(where + ": " + message);
  };
  if (!read_png_header(&src, png, info)) fail("not a readable PNG: " + std::string(src.message));
  const int64_t width = png_get_image_width(png, info), height = png_get_image_height(png, info);
  if (width <= 0 || height <= 0 || width * height > kMaxPixels)
    fail("PNG header gives " + std::to_string(width) + "x" + std::to_string(height) + " pixels; expected 1.." +
         std::to_string(kMaxPixels) + " pixels");
  if (png_get_channels(png, info) != 3 || png_get_rowbytes(png, info) != size_t(width) * 3)
    fail("unsupported PNG layout (" + std::to_string(png_get_channels(png, info)) + " channels after expansion)");
  RgbImage out;
  out.width = static_cast<int>(width);
  out.height = static_cast<int>(height);
  out.pixels.resize(size_t(width) * height * 3);
  std::vector<png_bytep> rows(height);
  for (int64_t y = 0; y < height; ++y) rows[y] = &out.pixels[size_t(y) * width * 3];
  if (!read_png_pixels(png, rows.data())) fail("corrupt PNG data: " + std::string(src.message));
  png_destroy_read_struct(&png, &info, nullptr);
  return out;
}

}  // namespace sensvla::io

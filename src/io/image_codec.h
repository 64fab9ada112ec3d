// Image codecs for camera frames and rendered pictures: JPEG through
// libjpeg-turbo (the simulator encodes sensor_msgs/CompressedImage frames,
// the dataset pipeline decodes them) and PNG through libpng's simplified API
// (renders for people: `inspect --png`, `viz`). Pixels are 8-bit RGB,
// row-major, rows packed (stride = 3 * width). Torch-free.
//
// Decoders treat their input as untrusted: a corrupt stream is a BadInput
// error that starts with `where` (a file, topic and offset) and says what
// was wrong; nothing is returned half-decoded.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace sensvla::io {

struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;  // (height, width, 3)
};

// JPEG with 4:2:0 chroma subsampling, quality 1..100. Reuses one compressor
// per thread, so encoding from several simulator threads is safe.
std::vector<uint8_t> encode_jpeg(const uint8_t* rgb, int width, int height, int quality = 90);

// Decodes a baseline or progressive JPEG (any subsampling, grey included)
// into RGB. `into` keeps its buffer between calls, so a decode loop
// allocates once.
RgbImage decode_jpeg(const uint8_t* data, size_t size, const std::string& where);
void decode_jpeg_into(const uint8_t* data, size_t size, const std::string& where, RgbImage* into);

// Width and height from the JPEG header alone.
void jpeg_dimensions(const uint8_t* data, size_t size, const std::string& where, int* width, int* height);

// The EXIF orientation (1..8) of a JPEG's APP1 "Exif" segment; 1 (upright)
// when there is none or it cannot be read. decode_jpeg ignores it (camera
// frames carry none); photo files may need it.
int jpeg_exif_orientation(const uint8_t* data, size_t size);
// Turns `image` upright for an EXIF orientation, as PIL's
// ImageOps.exif_transpose and torchvision's decode_image(...,
// apply_exif_orientation=True) do: 2 mirror, 3 rotate 180, 4 flip, 5
// transpose, 6 rotate 90 clockwise, 7 transverse, 8 rotate 90 counter-
// clockwise; 1 and unknown values leave it as is.
void apply_exif_orientation(int orientation, RgbImage* image);

// PNG (8-bit RGB) in memory, and written atomically to a file.
std::vector<uint8_t> encode_png(const uint8_t* rgb, int width, int height);
void write_png(const std::string& path, const uint8_t* rgb, int width, int height);
inline void write_png(const std::string& path, const RgbImage& image) {
  write_png(path, image.pixels.data(), image.width, image.height);
}

// Any PNG (grey, palette, alpha, 16-bit) converted to 8-bit RGB.
RgbImage decode_png(const uint8_t* data, size_t size, const std::string& where);

}  // namespace sensvla::io

#pragma once
// Reading and writing image files: the only place the library touches image files.
// Errors throw circlecal::Error with a message that names the file and the reason
// (docs/errors.md lists them).

#include <circlecal/image.hpp>
#include <circlecal/synth.hpp>

#include <cstdint>
#include <string>
#include <string_view>

namespace circlecal {

struct ImageReadOptions {
  // Refuse images with more pixels (width x height). Checked on the dimensions read from
  // the file's header, before anything is decoded or allocated for the pixels.
  std::int64_t max_pixels = 100'000'000;
  // Refuse files larger than this before reading them into memory (1 GiB).
  std::int64_t max_file_bytes = std::int64_t{1} << 30;
  // A truncated or partly corrupt file is an error by default: JPEG when libjpeg reports
  // lost or corrupt data (no EOI, a premature end of a data segment, extraneous bytes, a
  // bad Huffman code), PNG when a chunk is cut off, a CRC does not match or IEND is
  // missing, TIFF when a strip or tile lies beyond the end of the file. true: decode what
  // the codec can (OpenCV returns a cut JPEG whole, the rows after the cut not the picture;
  // libpng and libtiff still refuse a cut file) and report the damage through
  // read_image()'s `warning` instead.
  bool allow_truncated = false;
};

// The format and dimensions a file's header announces, read without decoding.
struct ImageHeader {
  std::string format;       // "PNG", "JPEG", "TIFF", "BMP", "PNM", "PFM", "WebP", "OpenEXR", "Radiance HDR", "Sun raster"
  std::int64_t width = 0;
  std::int64_t height = 0;
};

// Recognises the formats read_image() accepts and reads their dimensions from the header.
// Returns false with `*why` set for an unrecognised format or a header too short or
// inconsistent to give dimensions.
bool read_image_header(std::string_view bytes, ImageHeader* header, std::string* why);

// Reads 8- or 16-bit or float, greyscale or colour PNG, JPEG, TIFF, BMP, PNM/PFM, WebP,
// Radiance HDR and Sun raster files (OpenEXR when OpenCV allows it: OPENCV_IO_ENABLE_OPENEXR)
// into 8-bit grey units (image.hpp). Colour is converted with OpenCV's BGR->grey weights;
// alpha is dropped. Formats whose header we cannot read (JPEG 2000, GDAL's) are refused, so
// that no decoder is run on an image of unknown size. Float images are taken as grey values
// in 8-bit units; a NaN or infinite value is an error. A truncated or corrupt body is an
// error unless options.allow_truncated; then `*warning` (when given) says what is damaged,
// naming the file, and is empty for an intact file. The library never prints it.
GrayImage read_image(const std::string& path, const ImageReadOptions& options = {}, std::string* warning = nullptr);

// The same on the file's bytes already in memory; `name` is used in messages.
GrayImage decode_image(std::string_view bytes, const std::string& name, const ImageReadOptions& options = {},
                       std::string* warning = nullptr);

// Writes a PNG (u8 or u16; float32 is written as u16), atomically: a temporary file in the
// same directory, then a rename.
void write_png(const std::string& path, const GrayImage& image, SampleDepth depth);

}  // namespace circlecal

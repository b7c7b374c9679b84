#pragma once
// Reading and writing image files: the only place the library touches image files.
// Errors throw circlecal::Error with a message that names the file.

#include <circlecal/image.hpp>
#include <circlecal/synth.hpp>

#include <cstdint>
#include <string>

namespace circlecal {

struct ImageReadOptions {
  // Refuse larger images. Checked after decoding for now; OpenCV itself refuses images
  // above CV_IO_MAX_IMAGE_PIXELS (2^30) before allocating them.
  std::int64_t max_pixels = 100'000'000;
};

// Reads 8- or 16-bit greyscale or colour PNG, JPEG, TIFF (and whatever else OpenCV
// decodes) into 8-bit grey units (image.hpp). Colour is converted with OpenCV's BGR->grey
// weights; alpha is dropped.
GrayImage read_image(const std::string& path, const ImageReadOptions& options = {});

// Writes a PNG (u8 or u16; float32 is written as u16), atomically: a temporary file in the
// same directory, then a rename.
void write_png(const std::string& path, const GrayImage& image, SampleDepth depth);

}  // namespace circlecal

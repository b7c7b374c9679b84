#pragma once
// The greyscale PNGs that calibration images mostly are (8 or 16 bits a sample, not
// interlaced), decoded here instead of by OpenCV: libdeflate inflates the image data (about
// twice as fast as zlib, which libpng uses) and PNG's five row filters are undone here.
// The pixels are OpenCV's (libpng's) to the bit: 8-bit samples as they are, 16-bit ones in
// the machine's byte order. read_image() (image_io.cpp) calls it only for a file whose
// chunks it has checked (complete, CRCs matching, IEND present).
#include <opencv2/core.hpp>

#include <cstdint>
#include <cstddef>
#include <string_view>

namespace circlecal {

// CV_8UC1 or CV_16UC1 for a greyscale, non-interlaced 8- or 16-bit PNG whose image data
// inflates (Adler-32 checked) to exactly its filtered rows, with a valid filter type on
// every row; an empty Mat for any other PNG (colour, palette, fewer bits, interlaced) or
// data, which the caller leaves to cv::imdecode (and to its error reports).
cv::Mat decode_gray_png(std::string_view bytes);

// CRC-32 as PNG's chunks use it (ISO 3309), by libdeflate.
std::uint32_t png_crc32(const void* data, std::size_t size);

}  // namespace circlecal

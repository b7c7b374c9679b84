// Greyscale PNG decoding with libdeflate (see png_decode.hpp).
#include "io/png_decode.hpp"

#include "io/bytes.hpp"

#include <libdeflate.h>

#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace circlecal {
namespace {

using io_detail::be;

// PNG's filters undone in place on rows of 1 + row_bytes bytes (the filter type, then the
// row), bpp bytes a pixel; false for a filter type other than 0-4.
bool unfilter(std::uint8_t* raw, std::size_t row_bytes, std::size_t rows, std::size_t bpp) {
  const std::vector<std::uint8_t> zeros(row_bytes, 0);
  const std::uint8_t* prior = zeros.data();
  for (std::size_t r = 0; r < rows; ++r) {
    std::uint8_t* row = raw + r * (row_bytes + 1);
    const std::uint8_t type = row[0];
    std::uint8_t* x = row + 1;
    switch (type) {
      case 0: break;
      case 1:  // Sub
        for (std::size_t i = bpp; i < row_bytes; ++i) x[i] = static_cast<std::uint8_t>(x[i] + x[i - bpp]);
        break;
      case 2:  // Up
        for (std::size_t i = 0; i < row_bytes; ++i) x[i] = static_cast<std::uint8_t>(x[i] + prior[i]);
        break;
      case 3:  // Average
        for (std::size_t i = 0; i < row_bytes; ++i) {
          const unsigned left = i >= bpp ? x[i - bpp] : 0u;
          x[i] = static_cast<std::uint8_t>(x[i] + ((left + prior[i]) >> 1));
        }
        break;
      case 4:  // Paeth
        for (std::size_t i = 0; i < row_bytes; ++i) {
          const int a = i >= bpp ? x[i - bpp] : 0, b = prior[i], c = i >= bpp ? prior[i - bpp] : 0;
          const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
          const int pred = pa <= pb && pa <= pc ? a : (pb <= pc ? b : c);
          x[i] = static_cast<std::uint8_t>(x[i] + pred);
        }
        break;
      default: return false;
    }
    prior = x;
  }
  return true;
}

}  // namespace

std::uint32_t png_crc32(const void* data, std::size_t size) { return libdeflate_crc32(0, data, size); }

cv::Mat decode_gray_png(std::string_view b) {
  // IHDR: the first chunk, 13 bytes.
  if (b.size() < 8 + 12 + 13 || b.substr(12, 4) != "IHDR" || be(b, 8, 4) != 13) return {};
  const std::uint64_t width = be(b, 16, 4), height = be(b, 20, 4);
  const int depth = static_cast<unsigned char>(b[24]), colour = static_cast<unsigned char>(b[25]);
  const int compression = static_cast<unsigned char>(b[26]), filter = static_cast<unsigned char>(b[27]);
  const int interlace = static_cast<unsigned char>(b[28]);
  if (colour != 0 || (depth != 8 && depth != 16) || compression != 0 || filter != 0 || interlace != 0) return {};
  if (width == 0 || height == 0 || width > static_cast<std::uint64_t>(std::numeric_limits<int>::max()) ||
      height > static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
    return {};
  // The image data: the IDAT chunks' contents, concatenated.
  std::string idat;
  for (std::size_t p = 8; p + 12 <= b.size();) {
    const std::size_t len = be(b, p, 4);
    if (len > b.size() - p - 12) return {};
    const std::string_view type = b.substr(p + 4, 4);
    if (type == "IDAT") idat.append(b.data() + p + 8, len);
    if (type == "tRNS") return {};  // a transparent grey: OpenCV may add an alpha channel
    if (type == "IEND") break;
    p += 12 + len;
  }
  if (idat.empty()) return {};
  const std::size_t bpp = static_cast<std::size_t>(depth / 8);
  const std::size_t row_bytes = static_cast<std::size_t>(width) * bpp;
  if (row_bytes + 1 > std::numeric_limits<std::size_t>::max() / height) return {};
  const std::size_t raw_bytes = (row_bytes + 1) * height;
  // Deflate expands at most 1032:1: a header that needs more than its data can hold (a
  // forged size) is left to OpenCV before anything is allocated for it.
  if (raw_bytes / 1032 > idat.size()) return {};
  std::vector<std::uint8_t> raw(raw_bytes);
  const std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> inflater(
      libdeflate_alloc_decompressor(), libdeflate_free_decompressor);
  if (!inflater) return {};
  std::size_t got = 0;
  if (libdeflate_zlib_decompress(inflater.get(), idat.data(), idat.size(), raw.data(), raw.size(), &got) !=
          LIBDEFLATE_SUCCESS ||
      got != raw_bytes)
    return {};
  if (!unfilter(raw.data(), row_bytes, height, bpp)) return {};
  cv::Mat out(static_cast<int>(height), static_cast<int>(width), depth == 8 ? CV_8UC1 : CV_16UC1);
  for (int y = 0; y < out.rows; ++y) {
    const std::uint8_t* src = raw.data() + static_cast<std::size_t>(y) * (row_bytes + 1) + 1;
    if (depth == 8) {
      std::memcpy(out.ptr<std::uint8_t>(y), src, row_bytes);
    } else {
      std::uint16_t* dst = out.ptr<std::uint16_t>(y);
      for (std::size_t x = 0; x < width; ++x) dst[x] = static_cast<std::uint16_t>(src[2 * x] << 8 | src[2 * x + 1]);
    }
  }
  return out;
}

}  // namespace circlecal

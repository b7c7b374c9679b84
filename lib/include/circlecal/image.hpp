#pragma once
// A greyscale image as plain data: the type every stage after decoding works on.
//
// Pixel convention (docs/conventions.md): pixel (row r, col c) has its centre at
// (x, y) = (c, r) and covers [c-0.5, c+0.5] x [r-0.5, r+0.5].
// Grey values are in 8-bit units whatever the file's depth: a 16-bit file is divided by 257,
// so 0..65535 maps to 0..255 and keeps its extra precision as fractions.

#include <cstddef>
#include <vector>

namespace circlecal {

struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<float> pixels;  // row-major, width*height values

  GrayImage() = default;
  GrayImage(int w, int h, float fill = 0.0f)
      : width(w), height(h), pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), fill) {}

  bool empty() const { return width <= 0 || height <= 0; }
  float at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * width + x]; }
  float& at(int x, int y) { return pixels[static_cast<std::size_t>(y) * width + x]; }
  bool contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
};

// Which way a dot differs from its background.
enum class Polarity {
  dark,   // dark dot on a light background
  light,  // light dot on a dark background
  automatic
};

}  // namespace circlecal

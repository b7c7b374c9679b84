#pragma once
// Reading file headers: a file's bytes as a view, and big-endian integers in them. Private.

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace circlecal::io_detail {

using Bytes = std::string_view;

// The n-byte big-endian unsigned integer at `at` (the caller checks the bounds).
inline std::uint64_t be(Bytes b, std::size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
  return v;
}

}  // namespace circlecal::io_detail

#pragma once
// Small statistics shared across the library. Private to it.
//
// Order statistics of grey samples: whole greys 0..255 (every 8-bit image) are counted,
// into four histograms in turn so that runs of one grey do not wait on each other's
// increments, and a rank is read off the counts: the value nth_element finds, without its
// data-dependent branches (8% of spatial_moment's time at r = 60, ~4% of a photograph's
// detection). Any other value (16-bit or float greys, NaN, a negative zero) takes
// nth_element.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace circlecal::util {

using GreyCounts = std::array<std::array<std::uint32_t, 256>, 4>;

// Counts v's values into *count; false (the counts then unusable) when one is not a whole
// grey 0..255.
template <typename T>
bool count_greys(const std::vector<T>& v, GreyCounts* count) {
  *count = {};
  for (std::size_t i = 0; i < v.size(); ++i) {
    const T f = v[i];
    const bool in_range = f >= T(0) && f <= T(255);  // false for NaN
    const int g = in_range ? static_cast<int>(f) : 0;
    if (!in_range || static_cast<T>(g) != f || std::signbit(f)) return false;
    ++(*count)[i & 3][static_cast<std::size_t>(g)];
  }
  return true;
}

// The grey of rank k (0-based, k < the count's total).
inline int counted_rank(const GreyCounts& count, std::size_t k) {
  std::size_t below = 0;
  for (std::size_t g = 0; g < 256; ++g) {
    below += std::size_t{count[0][g]} + count[1][g] + count[2][g] + count[3][g];
    if (below > k) return static_cast<int>(g);
  }
  return 255;
}

// The value of rank k (0-based, k < size) of *v (reorders it unless counted).
template <typename T>
T rank_value(std::vector<T>* v, std::size_t k) {
  GreyCounts count;
  if (count_greys(*v, &count)) return static_cast<T>(counted_rank(count, k));
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(k), v->end());
  return (*v)[k];
}

// The rank of the q-quantile (0..1) among n > 0 values: min(n - 1, floor(q n)).
inline std::size_t quantile_rank(std::size_t n, double q) {
  return std::min(n - 1, static_cast<std::size_t>(q * static_cast<double>(n)));
}

// The median of *v (reorders it): the middle value, or the mean of the two middle ones for
// an even count; 0 when empty.
inline double median(std::vector<double>* v) {
  if (v->empty()) return 0.0;
  const std::size_t mid = v->size() / 2;
  GreyCounts count;
  if (count_greys(*v, &count)) {
    const double m = counted_rank(count, mid);
    return v->size() % 2 == 0 ? 0.5 * (m + counted_rank(count, mid - 1)) : m;
  }
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(mid), v->end());
  double m = (*v)[mid];
  if (v->size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(mid)));
  }
  return m;
}

}  // namespace circlecal::util

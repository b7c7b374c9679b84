#pragma once
// Small statistics shared across the library. Private to it.

#include <algorithm>
#include <cstddef>
#include <vector>

namespace circlecal::util {

// The median of *v (reorders it): the middle value, or the mean of the two middle ones for
// an even count; 0 when empty.
inline double median(std::vector<double>* v) {
  if (v->empty()) return 0.0;
  const std::size_t mid = v->size() / 2;
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(mid), v->end());
  double m = (*v)[mid];
  if (v->size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(mid)));
  }
  return m;
}

}  // namespace circlecal::util

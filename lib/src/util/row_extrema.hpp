#pragma once
// The least and largest float of a row, four lanes at a time (SSE2 on x86-64; the compiler
// does not vectorise these reductions itself). Max and min are exact, so the lanes' order
// does not change the result. Private.

#include <algorithm>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace circlecal::util {

// The largest of p[a..b) and m (no NaN).
inline float max_of(const float* p, int a, int b, float m) {
  int i = a;
#if defined(__SSE2__)
  if (b - a >= 8) {
    __m128 l0 = _mm_set1_ps(m), l1 = l0;
    for (; i + 8 <= b; i += 8) {
      l0 = _mm_max_ps(l0, _mm_loadu_ps(p + i));
      l1 = _mm_max_ps(l1, _mm_loadu_ps(p + i + 4));
    }
    float lane[4];
    _mm_storeu_ps(lane, _mm_max_ps(l0, l1));
    m = std::max(std::max(lane[0], lane[1]), std::max(lane[2], lane[3]));
  }
#endif
  for (; i < b; ++i) m = std::max(m, p[i]);
  return m;
}

// The least of p[a..b) and m (no NaN).
inline float min_of(const float* p, int a, int b, float m) {
  int i = a;
#if defined(__SSE2__)
  if (b - a >= 8) {
    __m128 l0 = _mm_set1_ps(m), l1 = l0;
    for (; i + 8 <= b; i += 8) {
      l0 = _mm_min_ps(l0, _mm_loadu_ps(p + i));
      l1 = _mm_min_ps(l1, _mm_loadu_ps(p + i + 4));
    }
    float lane[4];
    _mm_storeu_ps(lane, _mm_min_ps(l0, l1));
    m = std::min(std::min(lane[0], lane[1]), std::min(lane[2], lane[3]));
  }
#endif
  for (; i < b; ++i) m = std::min(m, p[i]);
  return m;
}

}  // namespace circlecal::util

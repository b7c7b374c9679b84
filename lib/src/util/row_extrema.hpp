#pragma once
// The least and largest float of a row, four lanes at a time (SSE2 on x86-64; the compiler
// does not vectorise these reductions itself). Max and min are exact, so the lanes' order
// does not change the result. Private.

#include <algorithm>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace circlecal::util {

// The largest (kLargest) or least of p[a..b) and m (no NaN).
template <bool kLargest>
float extreme_of(const float* p, int a, int b, float m) {
  const auto pick = [](float x, float y) { return kLargest ? std::max(x, y) : std::min(x, y); };
  int i = a;
#if defined(__SSE2__)
  if (b - a >= 8) {
    const auto pick4 = [](__m128 x, __m128 y) { return kLargest ? _mm_max_ps(x, y) : _mm_min_ps(x, y); };
    __m128 l0 = _mm_set1_ps(m), l1 = l0;
    for (; i + 8 <= b; i += 8) {
      l0 = pick4(l0, _mm_loadu_ps(p + i));
      l1 = pick4(l1, _mm_loadu_ps(p + i + 4));
    }
    float lane[4];
    _mm_storeu_ps(lane, pick4(l0, l1));
    m = pick(pick(lane[0], lane[1]), pick(lane[2], lane[3]));
  }
#endif
  for (; i < b; ++i) m = pick(m, p[i]);
  return m;
}

inline float max_of(const float* p, int a, int b, float m) { return extreme_of<true>(p, a, b, m); }
inline float min_of(const float* p, int a, int b, float m) { return extreme_of<false>(p, a, b, m); }

}  // namespace circlecal::util

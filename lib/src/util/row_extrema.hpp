#pragma once
// The least and largest float of a row, and the next float of a row not below a bound, four
// lanes at a time (SSE2 on x86-64; the compiler does not vectorise these reductions and
// early-exit searches itself). Max and min are exact, so the lanes' order does not change
// the result. Private.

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

// The first i in [a, b) with !(p[i] < t) (NaN counts as not below); b if there is none.
inline int first_not_below(const float* p, int a, int b, float t) {
  int i = a;
#if defined(__SSE2__)
  const __m128 vt = _mm_set1_ps(t);
  for (; i + 4 <= b; i += 4) {
    const int m = _mm_movemask_ps(_mm_cmpnlt_ps(_mm_loadu_ps(p + i), vt));
    if (m != 0) return i + __builtin_ctz(static_cast<unsigned>(m));
  }
#endif
  for (; i < b; ++i) {
    if (!(p[i] < t)) return i;
  }
  return b;
}

inline float max_of(const float* p, int a, int b, float m) { return extreme_of<true>(p, a, b, m); }
inline float min_of(const float* p, int a, int b, float m) { return extreme_of<false>(p, a, b, m); }

}  // namespace circlecal::util

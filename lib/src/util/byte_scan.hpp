#pragma once
// Scans of a byte row for a value, sixteen bytes at a time (SSE2 on x86-64; the compiler
// does not vectorise an early-exit search itself). Private.

#include <cstdint>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace circlecal::util {

// The first i in [a, b) with p[i] == v (kEqual) or p[i] != v (!kEqual); b if there is none.
template <bool kEqual>
int find_forward(const std::uint8_t* p, int a, int b, std::uint8_t v) {
  int i = a;
#if defined(__SSE2__)
  const __m128i vv = _mm_set1_epi8(static_cast<char>(v));
  for (; i + 16 <= b; i += 16) {
    int m = _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + i)), vv));
    if (!kEqual) m ^= 0xFFFF;
    if (m != 0) return i + __builtin_ctz(static_cast<unsigned>(m));
  }
#endif
  for (; i < b; ++i) {
    if ((p[i] == v) == kEqual) return i;
  }
  return b;
}

// The last i in [a, b) with p[i] == v (kEqual) or p[i] != v (!kEqual); a - 1 if there is none.
template <bool kEqual>
int find_backward(const std::uint8_t* p, int a, int b, std::uint8_t v) {
  int i = b;
#if defined(__SSE2__)
  const __m128i vv = _mm_set1_epi8(static_cast<char>(v));
  for (; i - 16 >= a; i -= 16) {
    int m = _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + i - 16)), vv));
    if (!kEqual) m ^= 0xFFFF;
    if (m != 0) return i - 16 + 31 - __builtin_clz(static_cast<unsigned>(m));
  }
#endif
  for (; i > a; --i) {
    if ((p[i - 1] == v) == kEqual) return i - 1;
  }
  return a - 1;
}

}  // namespace circlecal::util

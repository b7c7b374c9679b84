#pragma once
// Whether a row of floats is finite, as integer arithmetic that vectorises. Private.

#include <cstdint>
#include <cstring>

namespace circlecal::util {

// True when none of p[0 .. n) is infinite or NaN. A float is not finite exactly when its
// exponent bits are all ones; adding one to the exponent field then carries into bit 31,
// which no finite float's field reaches, so the OR of those sums over the row has bit 31 set
// iff some element is not finite (integer OR: the compiler vectorises the loop, which a
// floating-point test with an early exit defeats).
inline bool all_finite(const float* p, int n) {
  std::uint32_t any = 0;
  for (int i = 0; i < n; ++i) {
    std::uint32_t bits;
    std::memcpy(&bits, p + i, sizeof bits);
    any |= (bits & 0x7f800000u) + 0x00800000u;
  }
  return (any & 0x80000000u) == 0;
}

}  // namespace circlecal::util

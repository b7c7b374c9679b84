#pragma once
// The float that splits the floats as a double threshold does. Private.

#include <cmath>
#include <limits>

namespace circlecal::util {

// The least float f >= t: for every float v, v < t exactly when v < f (t finite, within
// the floats' range).
inline float least_float_not_below(double t) {
  float f = static_cast<float>(t);
  if (static_cast<double>(f) < t) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}

// The largest float f <= t: for every float v, v > t exactly when v > f.
inline float largest_float_not_above(double t) {
  float f = static_cast<float>(t);
  if (static_cast<double>(f) > t) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

}  // namespace circlecal::util

#pragma once
// The least and largest float of a row, in loops that vectorise. Private.

#include <algorithm>

namespace circlecal::util {

// The largest of p[a..b) and m (no NaN), in eight lanes that vectorise (max is exact, so
// the order does not matter).
inline float max_of(const float* p, int a, int b, float m) {
  float lane[8] = {m, m, m, m, m, m, m, m};
  int i = a;
  for (; i + 8 <= b; i += 8) {
    for (int l = 0; l < 8; ++l) lane[l] = std::max(lane[l], p[i + l]);
  }
  for (; i < b; ++i) lane[0] = std::max(lane[0], p[i]);
  for (int l = 1; l < 8; ++l) lane[0] = std::max(lane[0], lane[l]);
  return lane[0];
}

// The least of p[a..b) and m (no NaN), likewise.
inline float min_of(const float* p, int a, int b, float m) {
  float lane[8] = {m, m, m, m, m, m, m, m};
  int i = a;
  for (; i + 8 <= b; i += 8) {
    for (int l = 0; l < 8; ++l) lane[l] = std::min(lane[l], p[i + l]);
  }
  for (; i < b; ++i) lane[0] = std::min(lane[0], p[i]);
  for (int l = 1; l < 8; ++l) lane[0] = std::min(lane[0], lane[l]);
  return lane[0];
}

}  // namespace circlecal::util

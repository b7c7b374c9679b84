// util::find_forward / find_backward (lib/src/util/byte_scan.hpp) and util::first_not_below
// (lib/src/util/row_extrema.hpp) against a plain loop, and
// util::least_float_not_below / largest_float_not_above (lib/src/util/float_bounds.hpp)
// against the double comparison they replace.
#include "util/byte_scan.hpp"
#include "util/float_bounds.hpp"
#include "util/row_extrema.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace {

using circlecal::util::find_backward;
using circlecal::util::find_forward;

int plain_forward(const std::vector<std::uint8_t>& p, int a, int b, std::uint8_t v, bool equal) {
  for (int i = a; i < b; ++i)
    if ((p[static_cast<std::size_t>(i)] == v) == equal) return i;
  return b;
}

int plain_backward(const std::vector<std::uint8_t>& p, int a, int b, std::uint8_t v, bool equal) {
  for (int i = b - 1; i >= a; --i)
    if ((p[static_cast<std::size_t>(i)] == v) == equal) return i;
  return a - 1;
}

// Every range [a, b) of rows up to 70 bytes (so both the 16-byte lanes and the tail run,
// with the hit in either), sparse and dense rows of 0, 1 and 2.
TEST(ByteScan, AgreesWithAPlainLoop) {
  std::mt19937 rng(11);
  int hits = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 1 + trial % 70;
    const int density = trial % 4;  // how often a byte differs from the row's common value
    std::vector<std::uint8_t> p(static_cast<std::size_t>(n), 2);
    for (auto& c : p)
      if (static_cast<int>(rng() % 8) < density) c = static_cast<std::uint8_t>(rng() % 2);
    for (int a = 0; a <= n; ++a) {
      for (int b = a; b <= n; b += 1 + (b % 3)) {
        for (const std::uint8_t v : {std::uint8_t{0}, std::uint8_t{2}}) {
          const int f1 = find_forward<true>(p.data(), a, b, v), f0 = find_forward<false>(p.data(), a, b, v);
          const int b1 = find_backward<true>(p.data(), a, b, v), b0 = find_backward<false>(p.data(), a, b, v);
          ASSERT_EQ(f1, plain_forward(p, a, b, v, true)) << trial << " [" << a << ", " << b << ")";
          ASSERT_EQ(f0, plain_forward(p, a, b, v, false)) << trial << " [" << a << ", " << b << ")";
          ASSERT_EQ(b1, plain_backward(p, a, b, v, true)) << trial << " [" << a << ", " << b << ")";
          ASSERT_EQ(b0, plain_backward(p, a, b, v, false)) << trial << " [" << a << ", " << b << ")";
          hits += (f1 < b) + (b0 >= a);
        }
      }
    }
  }
  EXPECT_GT(hits, 100000);  // the scans did find things, not only run off the range
}

// Rows up to 40 floats (the four-float lanes and the tail), the bound equal to some values,
// and a NaN now and then (which is not below anything).
TEST(FirstNotBelow, AgreesWithAPlainLoop) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> level(0, 9);
  int hits = 0;
  for (int trial = 0; trial < 600; ++trial) {
    const int n = 1 + trial % 40;
    std::vector<float> p(static_cast<std::size_t>(n));
    for (auto& v : p) v = static_cast<float>(level(rng));
    if (trial % 7 == 0) p[static_cast<std::size_t>(rng() % n)] = std::numeric_limits<float>::quiet_NaN();
    const float t = 6.0f + 0.5f * static_cast<float>(trial % 3);  // 6, 6.5, 7
    for (int a = 0; a <= n; ++a) {
      for (int b = a; b <= n; ++b) {
        int want = b;
        for (int i = a; i < b; ++i)
          if (!(p[static_cast<std::size_t>(i)] < t)) {
            want = i;
            break;
          }
        ASSERT_EQ(circlecal::util::first_not_below(p.data(), a, b, t), want) << trial << " [" << a << ", " << b << ")";
        hits += want < b;
      }
    }
  }
  EXPECT_GT(hits, 50000);
}

// For thresholds that are floats, lie between two floats, or sit just beside a float, and
// values around them: v < t exactly when v < least_float_not_below(t), v > t exactly when
// v > largest_float_not_above(t).
TEST(FloatBounds, SplitTheFloatsAsTheDoubleDoes) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> grey(-300.0, 300.0);
  int split = 0;
  for (int i = 0; i < 20000; ++i) {
    double t = grey(rng);
    if (i % 3 == 0) t = static_cast<float>(t);  // exactly a float
    if (i % 3 == 1) t = std::nextafter(static_cast<double>(static_cast<float>(t)), i % 2 ? 1e9 : -1e9);
    const float below = circlecal::util::least_float_not_below(t);
    const float above = circlecal::util::largest_float_not_above(t);
    float v = std::nextafter(static_cast<float>(t), -1e9f);
    for (int k = 0; k < 4; ++k, v = std::nextafter(v, 1e9f)) {
      ASSERT_EQ(v < t, v < below) << t << " " << v;
      ASSERT_EQ(v > t, v > above) << t << " " << v;
      split += (v < t) != (v < static_cast<float>(t));  // where plain rounding would be wrong
    }
  }
  EXPECT_GT(split, 100);
}

}  // namespace

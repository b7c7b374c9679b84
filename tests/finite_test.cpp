// util::all_finite (lib/src/util/finite.hpp): the integer test against std::isfinite.
#include "util/finite.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

namespace {

float from_bits(std::uint32_t b) {
  float f;
  std::memcpy(&f, &b, sizeof f);
  return f;
}

// Every special value, alone and at every position of a row of ordinary values, agrees with
// std::isfinite; so do 200,000 random bit patterns (every exponent, both signs).
TEST(AllFinite, AgreesWithIsfinite) {
  const float specials[] = {0.0f, -0.0f, 1.0f, -1.0f, std::numeric_limits<float>::max(),
                            -std::numeric_limits<float>::max(), std::numeric_limits<float>::min(),
                            std::numeric_limits<float>::denorm_min(), std::numeric_limits<float>::infinity(),
                            -std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN(),
                            -std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::signaling_NaN(),
                            from_bits(0x7f800001u), from_bits(0xffffffffu), from_bits(0x7f7fffffu)};
  for (float v : specials) {
    EXPECT_EQ(circlecal::util::all_finite(&v, 1), std::isfinite(v)) << v;
    for (int at = 0; at < 37; ++at) {
      std::vector<float> row(37, 128.0f);
      row[static_cast<std::size_t>(at)] = v;
      EXPECT_EQ(circlecal::util::all_finite(row.data(), 37), std::isfinite(v)) << v << " at " << at;
    }
  }
  std::mt19937 rng(5);
  int non_finite = 0;
  for (int i = 0; i < 200000; ++i) {
    const float v = from_bits(static_cast<std::uint32_t>(rng()) | (i % 7 == 0 ? 0x7f800000u : 0u));
    non_finite += !std::isfinite(v);
    ASSERT_EQ(circlecal::util::all_finite(&v, 1), std::isfinite(v)) << i;
  }
  EXPECT_GT(non_finite, 20000);  // the patterns did reach the all-ones exponent
  EXPECT_TRUE(circlecal::util::all_finite(nullptr, 0));
}

}  // namespace

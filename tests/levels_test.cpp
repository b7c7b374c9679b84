// locate_detail::estimate_levels (lib/src/locate/common.cpp) against its definition: the
// medians of the samples (every pixel, or every other one in both axes for r > 12) of the
// window around the hint whose distance from the hint's centre puts them in the inner disk
// (d <= r / 2) or in the ring (1.3 r + 1 <= d <= 1.55 r + 1.5), tested pixel by pixel; and
// the order statistics under it and under model_fit's start (lib/src/util/stats.hpp)
// against a sorted copy.
#include "locate/common.hpp"
#include "util/stats.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace {

using circlecal::DotHint;
using circlecal::GrayImage;
using circlecal::Polarity;

float brute_median(std::vector<float> v) {
  if (v.empty()) return 0.0f;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The definition, one pixel at a time: (inner median, ring median, samples taken).
void brute_levels(const GrayImage& image, const DotHint& hint, float* dot, float* background, std::size_t* taken) {
  const double r = hint.radius_px;
  const int half = static_cast<int>(std::ceil(1.55 * r)) + 2;
  const int cx = static_cast<int>(std::lround(hint.center_px.x()));
  const int cy = static_cast<int>(std::lround(hint.center_px.y()));
  const int step = r > 12.0 ? 2 : 1;
  std::vector<float> inner, ring;
  for (int y = std::max(0, cy - half); y <= std::min(image.height - 1, cy + half); y += step)
    for (int x = std::max(0, cx - half); x <= std::min(image.width - 1, cx + half); x += step) {
      const double dx = x - hint.center_px.x(), dy = y - hint.center_px.y();
      const double d2 = dx * dx + dy * dy;
      if (d2 <= 0.25 * r * r) inner.push_back(image.at(x, y));
      else if (d2 >= (1.3 * r + 1.0) * (1.3 * r + 1.0) && d2 <= (1.55 * r + 1.5) * (1.55 * r + 1.5))
        ring.push_back(image.at(x, y));
    }
  *dot = brute_median(inner);
  *background = brute_median(ring);
  *taken = inner.size() + ring.size();
}

// Hints at random sub-pixel centres, whole and half radii (where the squared distances land
// on the bounds exactly), and dots cut by the image's edges, on three images: every pixel a
// different grey (its index, above 255: the medians by nth_element), so that a median of
// a different set of samples differs; whole greys 0..255 with many ties (counted); greys
// 1..255 with a non-whole one now and then (nth_element again); and greys 1..255 among a
// majority of negative zeros, which are not counted (the median keeps its sign).
TEST(EstimateLevels, TakesExactlyTheSamplesOfItsDefinition) {
  for (int kind = 0; kind < 4; ++kind) {
    GrayImage image;
    image.width = 97;
    image.height = 83;
    image.pixels.resize(static_cast<std::size_t>(image.width) * image.height);
    std::mt19937 rng(17 + kind);
    for (std::size_t i = 0; i < image.pixels.size(); ++i) {
      const float grey = static_cast<float>(kind == 1 ? rng() % 256 : 1 + rng() % 255);
      image.pixels[i] = kind == 0 ? static_cast<float>(i) : kind == 3 && rng() % 5 < 3 ? -0.0f : grey;
    }
    if (kind == 0) std::shuffle(image.pixels.begin(), image.pixels.end(), rng);
    if (kind == 2)
      for (std::size_t i = 0; i < image.pixels.size(); i += 7) image.pixels[i] = 100.5f;
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::size_t samples = 0;
    for (int trial = 0; trial < 3000; ++trial) {
      DotHint hint;
      const double r = trial % 3 == 0 ? 2 + trial % 30 : trial % 3 == 1 ? 0.5 * (4 + trial % 60) : 1.5 + 30.0 * unit(rng);
      // Centres on whole and half pixels too, and anywhere in the image (also near its edges).
      const double fx = trial % 5 == 0 ? 0.0 : trial % 5 == 1 ? 0.5 : unit(rng);
      const double fy = trial % 7 == 0 ? 0.0 : trial % 7 == 1 ? 0.5 : unit(rng);
      hint.center_px = {std::floor(image.width * unit(rng)) + fx, std::floor(image.height * unit(rng)) + fy};
      hint.radius_px = r;
      hint.polarity = Polarity::automatic;
      float dot = 0, background = 0;
      std::size_t taken = 0;
      brute_levels(image, hint, &dot, &background, &taken);
      const auto levels = circlecal::locate_detail::estimate_levels(image, hint);
      ASSERT_EQ(levels.dot, dot) << kind << " trial " << trial << " r " << r << " at " << hint.center_px.transpose();
      ASSERT_EQ(levels.background, background)
          << kind << " trial " << trial << " r " << r << " at " << hint.center_px.transpose();
      ASSERT_EQ(std::signbit(levels.dot), std::signbit(dot)) << kind << " trial " << trial;
      ASSERT_EQ(std::signbit(levels.background), std::signbit(background)) << kind << " trial " << trial;
      ASSERT_EQ(levels.polarity, dot < background ? Polarity::dark : Polarity::light);
      samples += taken;
    }
    EXPECT_GT(samples, 500000u) << kind;  // the dots did cover the image, not only its corners
  }
}

// Every rank, and the median (the mean of the two middle values for an even count), of
// vectors of whole greys 0..255 with ties (counted), of the same with one value that is not
// a whole grey (a half, 256, -1 or a negative zero: nth_element), of float and double
// samples, against a sorted copy, to the bit.
TEST(GreyRanks, AgreeWithASortedCopy) {
  std::mt19937 rng(23);
  int counted = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const std::size_t n = 1 + static_cast<std::size_t>(trial % 61);
    std::vector<double> base(n);
    for (double& x : base) x = static_cast<double>(rng() % (trial % 3 == 0 ? 4 : 256));
    const int odd = trial % 5;  // 0: all whole greys; else one odd value
    if (odd > 0) base[rng() % n] = odd == 1 ? 100.5 : odd == 2 ? 256.0 : odd == 3 ? -1.0 : -0.0;
    std::vector<double> sorted = base;
    std::sort(sorted.begin(), sorted.end());
    circlecal::util::GreyCounts counts;
    counted += circlecal::util::count_greys(base, &counts);
    for (std::size_t k = 0; k < n; ++k) {
      std::vector<double> d = base;
      std::vector<float> f(base.begin(), base.end());
      const double rd = circlecal::util::rank_value(&d, k);
      const float rf = circlecal::util::rank_value(&f, k);
      ASSERT_EQ(rd, sorted[k]) << trial << " rank " << k;
      ASSERT_EQ(rf, static_cast<float>(sorted[k])) << trial << " rank " << k;
      // -0.0 sorts beside 0.0: only the sign of a lone zero is defined.
      if (sorted[k] == 0.0 && std::count(base.begin(), base.end(), 0.0) == 1) {
        ASSERT_EQ(std::signbit(rd), std::signbit(sorted[k])) << trial << " rank " << k;
      }
    }
    std::vector<double> m = base;
    const double want = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2] + sorted[n / 2 - 1]);
    ASSERT_EQ(circlecal::util::median(&m), want) << trial;
  }
  EXPECT_GT(counted, 60);   // the counted path ran
  EXPECT_LT(counted, 340);  // and so did nth_element
}

}  // namespace

// Tests of the spatial-moment edge operators (lib/src/locate/moments.hpp): exact masks,
// Lyvers' straight-edge operator, the circular-edge model and its solver, and the per-point
// accuracy on exactly area-sampled disks (the seed paper's protocol, NOTES.md).

#include "locate/moments.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <thread>
#include <vector>

using circlecal::GrayImage;
namespace mom = circlecal::moments;

namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------- exact renderers

// Area of the polygon (shoelace, absolute value).
double polygon_area(const std::vector<std::array<double, 2>>& p) {
  double a = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& u = p[i];
    const auto& v = p[(i + 1) % p.size()];
    a += u[0] * v[1] - v[0] * u[1];
  }
  return 0.5 * std::abs(a);
}

// Area of the square [x0,x1] x [y0,y1] on the side nx*X + ny*Y >= d (exact polygon clip).
double halfplane_rect_area(double nx, double ny, double d, double x0, double x1, double y0, double y1) {
  const std::vector<std::array<double, 2>> sq = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  std::vector<std::array<double, 2>> out;
  for (std::size_t i = 0; i < sq.size(); ++i) {
    const auto& a = sq[i];
    const auto& b = sq[(i + 1) % sq.size()];
    const double fa = nx * a[0] + ny * a[1] - d, fb = nx * b[0] + ny * b[1] - d;
    if (fa >= 0) out.push_back(a);
    if ((fa >= 0) != (fb >= 0)) {
      const double t = fa / (fa - fb);
      out.push_back({a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])});
    }
  }
  return out.size() < 3 ? 0.0 : polygon_area(out);
}

// Area of the disk of radius r centred at the origin inside {x <= X, y <= Y}: the integral over
// x <= X of the length of [-s, s] ∩ (-inf, Y], s = sqrt(r^2 - x^2), done piecewise with the
// antiderivative S(x) = (x s + r^2 asin(x/r)) / 2 of s.
double disk_corner_area(double r, double X, double Y) {
  const double xe = std::clamp(X, -r, r);
  auto S = [r](double x) {
    const double s = std::sqrt(std::max(0.0, r * r - x * x));
    return 0.5 * (x * s + r * r * std::asin(std::clamp(x / r, -1.0, 1.0)));
  };
  if (Y <= -r) return 0.0;
  if (Y >= r) return 2.0 * (S(xe) - S(-r));
  const double a = std::sqrt(r * r - Y * Y);  // |x| < a: the line y = Y cuts the chord
  double area = 0.0;
  auto piece_full = [&](double lo, double hi) {  // full chord 2s (Y >= 0) or nothing (Y < 0)
    hi = std::min(hi, xe);
    if (hi > lo && Y >= 0) area += 2.0 * (S(hi) - S(lo));
  };
  piece_full(-r, -a);
  {
    const double lo = -a, hi = std::min(a, xe);
    if (hi > lo) area += Y * (hi - lo) + (S(hi) - S(lo));  // length Y + s
  }
  piece_full(a, r);
  return area;
}

// Fraction of pixel (x, y) covered by the disk (centre (cx, cy), radius r): exact.
double disk_pixel_coverage(double cx, double cy, double r, int x, int y) {
  const double X0 = x - 0.5 - cx, X1 = x + 0.5 - cx, Y0 = y - 0.5 - cy, Y1 = y + 0.5 - cy;
  return disk_corner_area(r, X1, Y1) - disk_corner_area(r, X0, Y1) - disk_corner_area(r, X1, Y0) +
         disk_corner_area(r, X0, Y0);
}

GrayImage render_disk(int w, int h, double cx, double cy, double r, double fg, double bg) {
  GrayImage img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img.at(x, y) = static_cast<float>(bg + (fg - bg) * disk_pixel_coverage(cx, cy, r, x, y));
  return img;
}

// ---------------------------------------------------------------- model helpers

// Rotated-frame moments (M'01 = M'11 = 0) into image-frame moments: inverse of eq. (1).
mom::Moments unrotate(const mom::Moments& r, double theta) {
  const double c = std::cos(theta), s = std::sin(theta);
  mom::Moments m;
  m.m00 = r.m00;
  m.m10 = c * r.m10;
  m.m01 = s * r.m10;
  m.m20 = c * c * r.m20 + s * s * r.m02;
  m.m02 = s * s * r.m20 + c * c * r.m02;
  m.m11 = c * s * (r.m20 - r.m02);
  return m;
}

// The seed's closed forms (eq. 2-5 in NOTES.md), first case: grey h + k inside the circle of
// radius R centred at (R + l, 0).
mom::Moments seed_closed_form(double R, double l, double h, double k) {
  const double xs = (l * l + 2.0 * l * R + 1.0) / (2.0 * (l + R));  // where the circles meet
  const double phi = std::acos(xs), s = std::sin(phi), a = std::asin(s / R);
  mom::Moments m;
  m.m00 = h * kPi + k * (phi - 2 * (R + l) * s + std::sin(2 * phi) / 2 + R * R * (a + std::sin(2 * a) / 2));
  m.m10 = k * ((1 - 2 * R * R - 2 * R * l - l * l) * s + (R + l) * R * R * (a + std::sin(2 * a) / 2));
  m.m02 = h * kPi / 4 +
          k * (phi / 4 - 2.0 / 3 * (R + l) * s * s * s - std::sin(4 * phi) / 16 +
               std::pow(R, 4) * (a / 4 - std::sin(4 * a) / 16));
  m.m20 = h * kPi / 4 +
          k * (phi / 4 + std::sin(2 * phi) / 6 + std::sin(4 * phi) / 48 - 2.0 / 3 * std::pow(R + l, 3) * s +
               (R + l) * (R + l) * R * R * (a + std::sin(2 * a) / 2) -
               (R + l) * R * R * R * (2 * s / R - 2.0 / 3 * s * s * s / (R * R * R)) +
               std::pow(R, 4) / 3 * (3 * a / 4 + std::sin(2 * a) / 2 + std::sin(4 * a) / 16));
  return m;
}

// The unit-contrast model D(c, l) from the seed's closed forms, both signs of c. For c < 0,
// D(c, l) is the disk minus the mirror image (x -> -x) of the seed's first case at
// (R = 1/|c|, -l): the seed's "second case".
mom::Moments seed_model(double c, double l) {
  if (c > 0) return seed_closed_form(1.0 / c, l, 0.0, 1.0);
  const mom::Moments s = seed_closed_form(-1.0 / c, -l, 0.0, 1.0);
  mom::Moments m;
  m.m00 = kPi - s.m00;
  m.m10 = s.m10;  // minus the mirrored (negated) M10
  m.m20 = kPi / 4 - s.m20;
  m.m02 = kPi / 4 - s.m02;
  return m;
}

double max_moment_diff(const mom::Moments& a, const mom::Moments& b) {
  return std::max({std::abs(a.m00 - b.m00), std::abs(a.m10 - b.m10), std::abs(a.m01 - b.m01),
                   std::abs(a.m20 - b.m20), std::abs(a.m11 - b.m11), std::abs(a.m02 - b.m02)});
}

bool all_finite(const mom::EdgeEstimate& e) {
  return e.normal.allFinite() && std::isfinite(e.l) && std::isfinite(e.k) && std::isfinite(e.h) &&
         std::isfinite(e.curvature) && std::isfinite(e.cos_phi) && e.point_px.allFinite();
}

}  // namespace

// ================================================================= masks

TEST(MomentMasks, SumsAreTheDiskMoments) {
  // Each mask's cells tile the unit disk, so the sums are the disk's own moments: pi, pi/4,
  // 0. The cells are integrated to rounding, so the sums agree to a few ulps of n^2 terms.
  constexpr double kTol = 1e-13;
  for (int n : {3, 5, 7, 9, 11}) {
    const mom::MomentMasks& m = mom::moment_masks(n);
    ASSERT_EQ(m.n, n);
    ASSERT_EQ(m.m00.size(), static_cast<std::size_t>(n * n));
    double s00 = 0, s10 = 0, s01 = 0, s20 = 0, s11 = 0, s02 = 0;
    for (int i = 0; i < n * n; ++i) {
      s00 += m.m00[i];
      s10 += m.m10[i];
      s01 += m.m01[i];
      s20 += m.m20[i];
      s11 += m.m11[i];
      s02 += m.m02[i];
    }
    EXPECT_NEAR(s00, kPi, kTol) << "n=" << n;
    EXPECT_NEAR(s20, kPi / 4, kTol) << "n=" << n;
    EXPECT_NEAR(s02, kPi / 4, kTol) << "n=" << n;
    EXPECT_NEAR(s10, 0.0, kTol) << "n=" << n;
    EXPECT_NEAR(s01, 0.0, kTol) << "n=" << n;
    EXPECT_NEAR(s11, 0.0, kTol) << "n=" << n;
  }
}

TEST(MomentMasks, SymmetriesAndInteriorCellsAreExact) {
  // Interior cells (wholly inside the disk) have a closed form: the product of 1-D integrals.
  // The symmetries u -> -u, v -> -v and u <-> v hold cell by cell. Both to rounding.
  constexpr double kTol = 1e-15;
  for (int n : {5, 7, 9}) {
    const mom::MomentMasks& m = mom::moment_masks(n);
    const double cell = 2.0 / n;
    auto at = [&](const std::vector<double>& v, int i, int j) { return v[static_cast<std::size_t>(i) * n + j]; };
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const int mi = n - 1 - i, mj = n - 1 - j;
        EXPECT_NEAR(at(m.m00, i, j), at(m.m00, mi, mj), kTol);
        EXPECT_NEAR(at(m.m10, i, j), -at(m.m10, i, mj), kTol);
        EXPECT_NEAR(at(m.m01, i, j), -at(m.m01, mi, j), kTol);
        EXPECT_NEAR(at(m.m11, i, j), -at(m.m11, i, mj), kTol);
        EXPECT_NEAR(at(m.m20, i, j), at(m.m02, j, i), kTol);
        EXPECT_NEAR(at(m.m10, i, j), at(m.m01, j, i), kTol);
        const double u0 = -1 + j * cell, u1 = u0 + cell, v0 = -1 + i * cell, v1 = v0 + cell;
        const double far_u = std::max(std::abs(u0), std::abs(u1)), far_v = std::max(std::abs(v0), std::abs(v1));
        if (far_u * far_u + far_v * far_v <= 1.0) {
          const double iu0 = u1 - u0, iu1 = (u1 * u1 - u0 * u0) / 2, iu2 = (u1 * u1 * u1 - u0 * u0 * u0) / 3;
          const double iv0 = v1 - v0, iv1 = (v1 * v1 - v0 * v0) / 2, iv2 = (v1 * v1 * v1 - v0 * v0 * v0) / 3;
          EXPECT_NEAR(at(m.m00, i, j), iu0 * iv0, kTol);
          EXPECT_NEAR(at(m.m10, i, j), iu1 * iv0, kTol);
          EXPECT_NEAR(at(m.m01, i, j), iu0 * iv1, kTol);
          EXPECT_NEAR(at(m.m20, i, j), iu2 * iv0, kTol);
          EXPECT_NEAR(at(m.m11, i, j), iu1 * iv1, kTol);
          EXPECT_NEAR(at(m.m02, i, j), iu0 * iv2, kTol);
        }
        const double near_u = (u0 <= 0 && u1 >= 0) ? 0.0 : std::min(std::abs(u0), std::abs(u1));
        const double near_v = (v0 <= 0 && v1 >= 0) ? 0.0 : std::min(std::abs(v0), std::abs(v1));
        if (near_u * near_u + near_v * near_v >= 1.0) {
          EXPECT_EQ(at(m.m00, i, j), 0.0);  // outside the disk
        }
      }
  }
  // n = 7: the four corner cells lie outside the disk; n = 5: they do not.
  EXPECT_EQ(mom::moment_masks(7).m00[0], 0.0);
  EXPECT_GT(mom::moment_masks(5).m00[0], 0.0);
}

TEST(MomentMasks, BoundaryCellsMatchBruteForce) {
  // Midpoint sub-sampling with S x S points per cell against the analytic cells. Only the
  // sub-cells cut by the circle are in error, each by at most its area: at most ~1.5 S of them
  // of area (2/(nS))^2, a worst case of 1.2e-4 for S = 2000, n = 5, but their errors are
  // of both signs and mostly cancel: measured 6.6e-7 (printed). Tolerance 2e-6 (the analytic
  // cells themselves are exact to ~1e-16, see the tests above).
  constexpr int S = 2000;
  constexpr double kTol = 2e-6;
  double worst = 0.0;
  for (int n : {5, 7}) {
    const mom::MomentMasks& m = mom::moment_masks(n);
    const double cell = 2.0 / n, hs = cell / S;
    const int c = n / 2;
    const std::vector<std::array<int, 2>> cells = {{0, 0}, {0, 1}, {0, c}, {1, 0}, {1, 1}, {c, 0}, {c, c}, {n - 1, 2}, {2, n - 1}};
    for (const auto& ij : cells) {
      const int i = ij[0], j = ij[1];
      const double u0 = -1 + j * cell, v0 = -1 + i * cell;
      double b[6] = {0, 0, 0, 0, 0, 0};
      for (int a = 0; a < S; ++a) {
        const double v = v0 + (a + 0.5) * hs;
        double r0 = 0, r1 = 0, r2 = 0;
        for (int bb = 0; bb < S; ++bb) {
          const double u = u0 + (bb + 0.5) * hs;
          if (u * u + v * v <= 1.0) {
            r0 += 1;
            r1 += u;
            r2 += u * u;
          }
        }
        b[0] += r0;
        b[1] += r1;
        b[2] += v * r0;
        b[3] += r2;
        b[4] += v * r1;
        b[5] += v * v * r0;
      }
      const std::size_t k = static_cast<std::size_t>(i) * n + j;
      const double exact[6] = {m.m00[k], m.m10[k], m.m01[k], m.m20[k], m.m11[k], m.m02[k]};
      for (int p = 0; p < 6; ++p) {
        EXPECT_NEAR(exact[p], b[p] * hs * hs, kTol) << "n=" << n << " cell (" << i << "," << j << ") moment " << p;
        worst = std::max(worst, std::abs(exact[p] - b[p] * hs * hs));
      }
    }
  }
  std::printf("[masks] worst |analytic - brute force| over the boundary cells: %.2e\n", worst);
}

TEST(MomentMasks, CachedAndThreadSafe) {
  const mom::MomentMasks* first = &mom::moment_masks(7);
  EXPECT_EQ(first, &mom::moment_masks(7));
  std::vector<const mom::MomentMasks*> got(8, nullptr);
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) threads.emplace_back([&got, t] { got[t] = &mom::moment_masks(13); });
  for (auto& th : threads) th.join();
  for (int t = 0; t < 8; ++t) EXPECT_EQ(got[t], got[0]);
  EXPECT_EQ(got[0]->n, 13);
  EXPECT_THROW(mom::moment_masks(4), std::invalid_argument);
  EXPECT_THROW(mom::moment_masks(1), std::invalid_argument);
}

TEST(ComputeMoments, MatchesNaiveCorrelation) {
  // The six sums against a straightforward loop; the same products in a different order, so
  // they agree to rounding (grey values up to 255, 81 terms: 1e-10 is ample).
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> grey(0.0f, 255.0f);
  GrayImage img(40, 30);
  for (float& p : img.pixels) p = grey(rng);
  for (int n : {3, 5, 7, 9}) {
    const mom::MomentMasks& m = mom::moment_masks(n);
    const int half = n / 2;
    for (int y = half; y < img.height - half; y += 3)
      for (int x = half; x < img.width - half; x += 4) {
        const mom::Moments got = mom::compute_moments(img, x, y, m);
        mom::Moments ref;
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < n; ++j) {
            const double f = img.at(x + j - half, y + i - half);
            const std::size_t k = static_cast<std::size_t>(i) * n + j;
            ref.m00 += m.m00[k] * f;
            ref.m10 += m.m10[k] * f;
            ref.m01 += m.m01[k] * f;
            ref.m20 += m.m20[k] * f;
            ref.m11 += m.m11[k] * f;
            ref.m02 += m.m02[k] * f;
          }
        EXPECT_LT(max_moment_diff(got, ref), 1e-10) << "n=" << n << " at " << x << "," << y;
      }
  }
  // A constant image gives g times the disk's moments.
  GrayImage flat(9, 9, 100.0f);
  const mom::Moments f = mom::compute_moments(flat, 4, 4, mom::moment_masks(7));
  EXPECT_NEAR(f.m00, 100 * kPi, 1e-11);
  EXPECT_NEAR(f.m20, 25 * kPi, 1e-11);
  EXPECT_NEAR(f.m02, 25 * kPi, 1e-11);
  EXPECT_NEAR(f.m10, 0.0, 1e-11);
  EXPECT_NEAR(f.m01, 0.0, 1e-11);
  EXPECT_NEAR(f.m11, 0.0, 1e-11);
}

// ================================================================= Lyvers

TEST(Lyvers, ExactOnTheContinuousStraightEdgeModel) {
  // Moments of the continuous straight edge (the c = 0 model) rotated by theta: Lyvers'
  // formulas are exact there, so l, k, h come back to rounding.
  for (double theta : {0.0, 0.4, 1.9, -2.7})
    for (double l : {-0.4, -0.1, 0.0, 0.2, 0.55}) {
      const mom::Moments m = unrotate(mom::circular_edge_model_moments(0.0, l, 40.0, 120.0), theta);
      const mom::EdgeEstimate e = mom::lyvers_edge(m, 10, 20, 7);
      ASSERT_TRUE(e.solved);
      EXPECT_NEAR(e.l, l, 1e-12);
      EXPECT_NEAR(e.k, 120.0, 1e-9);
      EXPECT_NEAR(e.h, 40.0, 1e-9);
      EXPECT_NEAR(std::remainder(std::atan2(e.normal.y(), e.normal.x()) - theta, 2 * kPi), 0.0, 1e-12);
      EXPECT_NEAR(e.point_px.x(), 10 + 3.5 * l * std::cos(theta), 1e-11);
      EXPECT_NEAR(e.point_px.y(), 20 + 3.5 * l * std::sin(theta), 1e-11);
    }
}

TEST(Lyvers, RecoversSampledStraightEdges) {
  // Exactly area-sampled half-planes: grey 60 on one side, 150 on the other, at 48 angles and
  // offsets up to 0.6 px from the mask centre (inside the acceptance band sqrt(2)/n * n/2 =
  // 0.71 px). The masks treat every pixel as constant over its square, which a pixel cut by
  // the edge is not, so Lyvers' point is not exact on sampled data. Measured worst distance
  // to the true line: 0.069 / 0.028 / 0.020 px for n = 5 / 7 / 9 (rms 0.031 / 0.016 / 0.010
  // px, growing with the offset); contrast 5.9 / 3.1 / 1.9 %; normal 0.017 / 0.005 / 0.004
  // rad. Bounds: those with ~30% margin.
  struct Case {
    int n;
    double line_px, contrast_rel, angle_rad;
  };
  const double h = 60.0, k = 90.0;
  for (const Case cs : {Case{5, 0.09, 0.08, 0.022}, Case{7, 0.037, 0.04, 0.0065}, Case{9, 0.025, 0.025, 0.005}}) {
    const int n = cs.n;
    const mom::MomentMasks& masks = mom::moment_masks(n);
    double worst = 0.0, worst_k = 0.0, worst_t = 0.0, sum2 = 0.0;
    int count = 0;
    for (int ia = 0; ia < 48; ++ia) {
      const double angle = -kPi + ia * (2 * kPi / 48) + 0.01;
      const double nx = std::cos(angle), ny = std::sin(angle);  // normal towards the bright side
      for (double offset : {-0.6, -0.35, -0.1, 0.0, 0.15, 0.4, 0.6}) {
        const int W = 15, cx = 7, cy = 7;
        // The line nx X + ny Y = d passes at signed distance `offset` from the centre pixel.
        const double d = nx * cx + ny * cy + offset;
        GrayImage img(W, W);
        for (int y = 0; y < W; ++y)
          for (int x = 0; x < W; ++x)
            img.at(x, y) = static_cast<float>(h + k * halfplane_rect_area(nx, ny, d, x - 0.5, x + 0.5, y - 0.5, y + 0.5));
        const mom::EdgeEstimate e = mom::lyvers_edge(mom::compute_moments(img, cx, cy, masks), cx, cy, n);
        ASSERT_TRUE(e.solved);
        EXPECT_TRUE(mom::edge_accepted(e, n, 20.0));
        const double dist = nx * e.point_px.x() + ny * e.point_px.y() - d;
        const double dk = std::abs(e.k - k) / k, dt = std::abs(std::remainder(std::atan2(e.normal.y(), e.normal.x()) - angle, 2 * kPi));
        worst = std::max(worst, std::abs(dist));
        worst_k = std::max(worst_k, dk);
        worst_t = std::max(worst_t, dt);
        sum2 += dist * dist;
        ++count;
        EXPECT_LT(std::abs(dist), cs.line_px) << "n=" << n << " angle " << angle << " offset " << offset;
        EXPECT_LT(dk, cs.contrast_rel) << "n=" << n << " angle " << angle << " offset " << offset;
        EXPECT_LT(dt, cs.angle_rad) << "n=" << n << " angle " << angle << " offset " << offset;
      }
    }
    std::printf("[lyvers] n=%d straight edges: line distance rms %.4f px, worst %.4f px; contrast %.4f rel; "
                "normal %.4f rad\n",
                n, std::sqrt(sum2 / count), worst, worst_k, worst_t);
  }
}

// ================================================================= circular-edge model

TEST(CircularModel, MatchesSeedClosedForms) {
  // The seed's eq. 2-5 against the quadrature model, both cases (c > 0 and, via the mirror
  // relation, c < 0). The closed forms cancel catastrophically as R grows (terms of size R^4
  // cancel to O(1)), so the tolerance grows like R^3 eps-ish; the quadrature does not
  // (next test).
  double worst_small = 0.0, worst_50 = 0.0;
  for (double R : {1.5, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0})
    for (double l : {-0.3, 0.0, 0.25})
      for (double sign : {1.0, -1.0}) {
        const double c = sign / R;
        const mom::Moments q = mom::circular_edge_model_moments(c, l, 0.0, 1.0);
        const mom::Moments s = seed_model(c, l);
        const double tol = 1e-14 * (1.0 + R * R * R);
        EXPECT_LT(max_moment_diff(q, s), tol) << "R=" << R << " l=" << l << " sign " << sign;
        if (R <= 10) worst_small = std::max(worst_small, max_moment_diff(q, s));
        if (R == 50) worst_50 = std::max(worst_50, max_moment_diff(q, s));
        EXPECT_EQ(q.m01, 0.0);
        EXPECT_EQ(q.m11, 0.0);
      }
  std::printf("[model] |quadrature - seed closed form|: %.2e for R <= 10, %.2e at R = 50\n", worst_small, worst_50);
  // h enters as h times the disk's moments.
  const mom::Moments a = mom::circular_edge_model_moments(0.3, 0.1, 0.0, 70.0);
  const mom::Moments b = mom::circular_edge_model_moments(0.3, 0.1, 25.0, 70.0);
  EXPECT_NEAR(b.m00 - a.m00, 25 * kPi, 1e-12);
  EXPECT_NEAR(b.m20 - a.m20, 25 * kPi / 4, 1e-12);
  EXPECT_NEAR(b.m02 - a.m02, 25 * kPi / 4, 1e-12);
  EXPECT_NEAR(b.m10, a.m10, 1e-12);
}

TEST(CircularModel, StableThroughTheStraightEdge) {
  // At c = 0 the model is the straight edge: M10 = (2/3)(1-l^2)^{3/2},
  // 4 M20 - M00 = 2 l (1-l^2)^{3/2}, M00 = acos(l) - l sqrt(1-l^2) (k = 1, h = 0), and it is
  // smooth in c: |M(c) - M(0)| is O(|c|), with no cancellation at tiny c (where the closed
  // forms fail completely). Tolerance: quadrature accuracy, 1e-13.
  for (double l : {-0.5, -0.1, 0.0, 0.3}) {
    const double s = std::sqrt(1 - l * l);
    const mom::Moments m0 = mom::circular_edge_model_moments(0.0, l, 0.0, 1.0);
    EXPECT_NEAR(m0.m10, 2.0 / 3 * s * s * s, 1e-13);
    EXPECT_NEAR(4 * m0.m20 - m0.m00, 2 * l * s * s * s, 1e-13);
    EXPECT_NEAR(m0.m00, std::acos(l) - l * s, 1e-13);
    // At c = 0, f2 = (4 M02 - M00)/M10 = -l (derived in moments.cpp).
    EXPECT_NEAR((4 * m0.m02 - m0.m00) / m0.m10, -l, 1e-12);
    for (double c : {1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6}) {
      const mom::Moments mc = mom::circular_edge_model_moments(c, l, 0.0, 1.0);
      // First order in c: dM00/dc = -(1-l^2)^{3/2}/3 at c = 0 (the strip x in [l, l + c y^2/2]).
      EXPECT_NEAR(mc.m00 - m0.m00, -c * s * s * s / 3, 1e-13 + 2 * c * c) << "c=" << c;
      EXPECT_LT(max_moment_diff(mc, m0), 1e-13 + std::abs(c));
    }
  }
}

TEST(CircularModel, MatchesBruteForce2D) {
  // Midpoint rule on a G x G grid over [-1,1]^2 with the indicator of the region. The grid
  // cells cut by the two boundaries (about 4G of them, area (2/G)^2 each) bound the error by
  // ~16/G = 4e-3 in the worst case; their errors mostly cancel: measured 1.4e-5 at G = 4000.
  // Tolerance 5e-5 (the model is accurate to 1e-13; this test is about the geometry: signs,
  // the mirror case x* < 0, negative curvature).
  constexpr int G = 4000;
  constexpr double kTol = 5e-5;
  const double hs = 2.0 / G;
  double worst = 0.0;
  const std::vector<std::array<double, 2>> cases = {{0.3, 0.1}, {-0.6, -0.3}, {0.7, -0.45}, {-0.9, 0.2}, {0.05, -0.05}};
  for (const auto& cl : cases) {
    const double c = cl[0], l = cl[1];
    double b[4] = {0, 0, 0, 0};
    for (int a = 0; a < G; ++a) {
      const double y = -1 + (a + 0.5) * hs;
      const double xb = l + c * y * y / (1 + std::sqrt(1 - c * c * y * y));
      for (int bb = 0; bb < G; ++bb) {
        const double x = -1 + (bb + 0.5) * hs;
        if (x * x + y * y <= 1.0 && x >= xb) {
          b[0] += 1;
          b[1] += x;
          b[2] += x * x;
          b[3] += y * y;
        }
      }
    }
    for (double& v : b) v *= hs * hs;
    const mom::Moments m = mom::circular_edge_model_moments(c, l, 0.0, 1.0);
    EXPECT_NEAR(m.m00, b[0], kTol) << "c=" << c << " l=" << l;
    EXPECT_NEAR(m.m10, b[1], kTol) << "c=" << c << " l=" << l;
    EXPECT_NEAR(m.m20, b[2], kTol) << "c=" << c << " l=" << l;
    EXPECT_NEAR(m.m02, b[3], kTol) << "c=" << c << " l=" << l;
    worst = std::max({worst, std::abs(m.m00 - b[0]), std::abs(m.m10 - b[1]), std::abs(m.m20 - b[2]), std::abs(m.m02 - b[3])});
  }
  std::printf("[model] worst |quadrature - brute force 2D|: %.2e\n", worst);
}

// ================================================================= circular-edge solver

TEST(CircularEdge, RecoversModelParameters) {
  // Moments of the model itself, rotated by theta: the solver must return (c, l, k, h). With
  // k < 0 the bright side is the other one, so the operator sees the mirrored problem:
  // theta + pi, (-c, -l), contrast -k and reference grey h + k; the edge point is the same.
  // Error budget: solver quadrature <= 1e-11 in the ratio equations, Newton stopped at a step
  // below 2e-6 (so the residual error is ~step^2); measured worst 1e-11. Tolerance 1e-8.
  constexpr double kTol = 1e-8;
  const int n = 7, x = 30, y = 40;
  int count = 0;
  double worst = 0.0;
  // c = +-0.9 lies outside the solver's table of starting points: the fallback start (the
  // curvature guess) is exercised there.
  for (double c : {-0.9, -0.6, -0.2, -0.01, 0.0, 0.01, 0.3, 0.7, 0.9})
    for (double l : {-0.3, 0.0, 0.25})
      for (double theta : {0.0, 0.7, 2.2, -1.3, -2.9})
        for (double k : {90.0, -70.0})
          for (int guess = 0; guess < 3; ++guess) {
            const double h = 45.0;
            const mom::Moments m = unrotate(mom::circular_edge_model_moments(c, l, h, k), theta);
            const double ce = k > 0 ? c : -c, le = k > 0 ? l : -l, ke = std::abs(k), he = k > 0 ? h : h + k;
            const double te = k > 0 ? theta : theta + kPi;
            // Start from the true curvature, from zero (straight), and from a 30% wrong one.
            const double c_guess = guess == 0 ? ce : guess == 1 ? 0.0 : 1.3 * ce + 0.05;
            const mom::EdgeEstimate e = mom::circular_edge(m, x, y, n, c_guess);
            ASSERT_TRUE(e.solved) << "c=" << c << " l=" << l << " theta=" << theta << " k=" << k;
            EXPECT_NEAR(e.curvature, ce, kTol);
            EXPECT_NEAR(e.l, le, kTol);
            EXPECT_NEAR(e.k, ke, kTol * ke);
            EXPECT_NEAR(e.h, he, kTol * ke);
            EXPECT_NEAR(std::remainder(std::atan2(e.normal.y(), e.normal.x()) - te, 2 * kPi), 0.0, 1e-12);
            // phi: where the arc meets the unit circle, cos(phi) = x*.
            const double xs = (ce * (1 + le * le) + 2 * le) / (2 * (ce * le + 1));
            EXPECT_NEAR(e.cos_phi, xs, 1e-8);
            // Edge point: the arc's crossing of the normal through the mask centre.
            EXPECT_NEAR(e.point_px.x(), x + 0.5 * n * l * std::cos(theta), kTol * n);
            EXPECT_NEAR(e.point_px.y(), y + 0.5 * n * l * std::sin(theta), kTol * n);
            EXPECT_TRUE(all_finite(e));
            worst = std::max({worst, std::abs(e.curvature - ce), std::abs(e.l - le), std::abs(e.k - ke) / ke,
                              std::abs(e.h - he) / ke});
            ++count;
          }
  EXPECT_EQ(count, 9 * 3 * 5 * 2 * 3);
  std::printf("[solver] worst parameter error on model moments: %.2e\n", worst);
}

namespace {

struct DiskStats {
  double rms_circular = 0, rms_lyvers = 0, max_circular = 0, rms_lyvers_own = 0;
  int accepted = 0, lyvers_accepted = 0;
  int inside = 0, outside = 0;  // accepted pixels whose centre is inside / outside the circle
};

// Radial errors |dist(point, centre) - r| of the edge points from every pixel within 1.5 px of
// the circle, on exactly area-sampled disks of radius r at several sub-pixel centres.
DiskStats disk_radial_errors(int n, bool dark_dot, double r) {
  const double fg = dark_dot ? 50.0 : 150.0, bg = dark_dot ? 150.0 : 50.0;
  const double min_contrast = 20.0;
  // Signed curvature in mask units: a dark dot bends away from the bright side.
  const double c_guess = (dark_dot ? -1.0 : 1.0) * 0.5 * n / r;
  const mom::MomentMasks& masks = mom::moment_masks(n);
  DiskStats st;
  double s2c = 0, s2l = 0, s2lo = 0;
  const std::vector<std::array<double, 2>> centres = {{32.0, 32.0}, {32.3, 31.7}, {31.5, 32.5}, {32.21, 32.88}, {31.9, 32.45}};
  for (const auto& ctr : centres) {
    const GrayImage img = render_disk(65, 65, ctr[0], ctr[1], r, fg, bg);
    const int half = n / 2;
    for (int y = half; y < img.height - half; ++y)
      for (int x = half; x < img.width - half; ++x) {
        const double d = std::hypot(x - ctr[0], y - ctr[1]);
        if (std::abs(d - r) > 1.5) continue;
        const mom::Moments m = mom::compute_moments(img, x, y, masks);
        const mom::EdgeEstimate ec = mom::circular_edge(m, x, y, n, c_guess);
        const mom::EdgeEstimate el = mom::lyvers_edge(m, x, y, n);
        const double errl = std::hypot(el.point_px.x() - ctr[0], el.point_px.y() - ctr[1]) - r;
        if (mom::edge_accepted(el, n, min_contrast)) {
          s2lo += errl * errl;
          ++st.lyvers_accepted;
        }
        if (!mom::edge_accepted(ec, n, min_contrast)) continue;
        const double errc = std::hypot(ec.point_px.x() - ctr[0], ec.point_px.y() - ctr[1]) - r;
        s2c += errc * errc;
        s2l += errl * errl;
        st.max_circular = std::max(st.max_circular, std::abs(errc));
        ++st.accepted;
        ++(d < r ? st.inside : st.outside);
      }
  }
  st.rms_circular = std::sqrt(s2c / std::max(st.accepted, 1));
  st.rms_lyvers = std::sqrt(s2l / std::max(st.accepted, 1));
  st.rms_lyvers_own = std::sqrt(s2lo / std::max(st.lyvers_accepted, 1));
  return st;
}

}  // namespace

TEST(CircularEdge, AccurateOnAreaSampledDisks) {
  // Radius 20 px, grey 50 on 150 and 150 on 50 (the seed's protocol). NOTES.md reports a
  // per-point radial error of 0.037 / 0.018 / 0.011 px for n = 5 / 7 / 9 for a careful
  // circular operator, and 0.06 / 0.10 / 0.17 px for Lyvers. Measured here (pixels within
  // 1.5 px of the circle that pass the acceptance test, 5 sub-pixel centres): circular 0.044 /
  // 0.019 / 0.0115 px, Lyvers 0.062 / 0.100 / 0.165 px on the same points, identical for both
  // polarities (the operator is symmetric under I -> const - I). Bounds: measured + ~25%;
  // Lyvers must be worse on the same pixels by 1.2x / 3x / 5x (measured 1.4x / 5.2x / 14x).
  struct Case {
    int n;
    double bound_px, lyvers_factor;
  };
  for (const Case cs : {Case{5, 0.055, 1.2}, Case{7, 0.025, 3.0}, Case{9, 0.015, 5.0}})
    for (bool dark : {true, false}) {
      const DiskStats st = disk_radial_errors(cs.n, dark, 20.0);
      std::printf("[disk r=20] n=%d %s: circular rms %.4f px (max %.4f, %d pts), lyvers rms %.4f px same pts, "
                  "%.4f px own %d pts\n",
                  cs.n, dark ? "dark " : "light", st.rms_circular, st.max_circular, st.accepted, st.rms_lyvers,
                  st.rms_lyvers_own, st.lyvers_accepted);
      // Every boundary pixel whose edge is within sqrt(2)/n (normalised) passes: ~4 per px of
      // arc length per centre for 5 centres is far above 300.
      EXPECT_GT(st.accepted, 300) << "n=" << cs.n;
      EXPECT_GT(st.inside, 100) << "n=" << cs.n;  // edge pixels on both sides of the boundary
      EXPECT_GT(st.outside, 100) << "n=" << cs.n;
      EXPECT_LT(st.rms_circular, cs.bound_px) << "n=" << cs.n << (dark ? " dark" : " light");
      EXPECT_GT(st.rms_lyvers, cs.lyvers_factor * st.rms_circular) << "n=" << cs.n << (dark ? " dark" : " light");
    }
}

// ================================================================= edge cases

TEST(EdgeCases, ConstantAndDegenerateInputs) {
  const mom::MomentMasks& masks = mom::moment_masks(7);
  for (float g : {0.0f, 128.0f}) {
    GrayImage flat(11, 11, g);
    const mom::Moments m = mom::compute_moments(flat, 5, 5, masks);
    const mom::EdgeEstimate el = mom::lyvers_edge(m, 5, 5, 7);
    const mom::EdgeEstimate ec = mom::circular_edge(m, 5, 5, 7, 0.2);
    EXPECT_FALSE(el.solved);
    EXPECT_FALSE(ec.solved);
    EXPECT_FALSE(mom::edge_accepted(el, 7, 5.0));
    EXPECT_FALSE(mom::edge_accepted(ec, 7, 5.0));
    EXPECT_TRUE(all_finite(el));
    EXPECT_TRUE(all_finite(ec));
  }
  // NaN moments and NaN curvature guesses: not solved, outputs finite.
  mom::Moments bad;
  bad.m00 = std::numeric_limits<double>::quiet_NaN();
  bad.m10 = 1.0;
  const mom::EdgeEstimate eb = mom::circular_edge(bad, 3, 4, 7, 0.1);
  EXPECT_FALSE(eb.solved);
  EXPECT_TRUE(all_finite(eb));
  EXPECT_FALSE(mom::lyvers_edge(bad, 3, 4, 7).solved);
  const mom::Moments good = unrotate(mom::circular_edge_model_moments(0.2, 0.1, 50, 100), 0.3);
  const mom::EdgeEstimate eg = mom::circular_edge(good, 3, 4, 7, std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(eg.solved);
  EXPECT_NEAR(eg.l, 0.1, 1e-8);
  // Random noise: whatever is solved, every output is finite.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> grey(0.0f, 255.0f);
  GrayImage noise(40, 40);
  for (float& p : noise.pixels) p = grey(rng);
  for (int y = 4; y < 36; ++y)
    for (int x = 4; x < 36; ++x) {
      const mom::Moments m = mom::compute_moments(noise, x, y, masks);
      EXPECT_TRUE(all_finite(mom::circular_edge(m, x, y, 7, -0.3)));
      EXPECT_TRUE(all_finite(mom::lyvers_edge(m, x, y, 7)));
    }
}

TEST(EdgeCases, AcceptanceTest) {
  mom::EdgeEstimate e;
  e.solved = true;
  e.k = -30.0;  // the sign of k does not matter
  e.l = 0.19;   // sqrt(2)/7 = 0.2020
  EXPECT_TRUE(mom::edge_accepted(e, 7, 20.0));
  EXPECT_FALSE(mom::edge_accepted(e, 7, 30.0));  // |k| must exceed the threshold
  EXPECT_FALSE(mom::edge_accepted(e, 9, 20.0));  // sqrt(2)/9 = 0.157
  e.l = -0.21;
  EXPECT_FALSE(mom::edge_accepted(e, 7, 20.0));
  e.l = 0.0;
  e.solved = false;
  EXPECT_FALSE(mom::edge_accepted(e, 7, 20.0));
}

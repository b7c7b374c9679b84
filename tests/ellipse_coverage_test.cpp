// Exact ellipse / disk coverage (lib/src/geometry/ellipse_coverage.cpp) against independent
// references: an analytic disk ∩ rectangle area written here, and semi-analytic row
// integration (exact chord per row, midpoint rule across rows) for rotated ellipses and
// polygons.

#include "geometry/coverage.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace {

using circlecal::coverage::disk_convex_polygon_area;
using circlecal::coverage::ellipse_pixel_coverage;
using Eigen::Matrix2d;
using Eigen::Vector2d;

constexpr double kPi = 3.14159265358979323846;

// The reference runs in long double (64-bit mantissa on x86) where available.
using Real = long double;
constexpr bool kExtendedReference = std::numeric_limits<Real>::digits >= 64;

// ∫ sqrt(r² - t²) dt = r²/2 (α + sin α cos α), t = r sin α; α from atan2 of an accurately
// computed chord so that it stays well conditioned near t = ±r.
Real chord_antiderivative(Real t, Real r) {
  t = std::clamp(t, -r, r);
  const Real s = std::sqrt((r - t) * (r + t));
  const Real alpha = std::atan2(t, s);
  return 0.5L * (t * s + r * r * alpha);
}

// Independent analytic area of disk(c, r) ∩ [x0, x1] x [y0, y1]: integrate the clipped
// vertical chord in x, split where the chord's ends cross y0 or y1 so that each piece is a
// constant or ±sqrt(r² - t²).
double reference_disk_rect(Vector2d c, double r_in, double x0_in, double x1_in, double y0_in, double y1_in) {
  const Real r = r_in;
  const Real x0 = Real(x0_in) - c.x(), x1 = Real(x1_in) - c.x();
  const Real y0 = Real(y0_in) - c.y(), y1 = Real(y1_in) - c.y();
  const Real a = std::max(x0, -r), b = std::min(x1, r);
  if (a >= b) return 0.0;
  std::vector<Real> br = {a, b};
  for (Real yy : {y0, y1}) {
    if (std::abs(yy) < r) {
      const Real t = std::sqrt((r - yy) * (r + yy));
      for (Real s : {-t, t}) {
        if (s > a && s < b) br.push_back(s);
      }
    }
  }
  std::sort(br.begin(), br.end());
  Real area = 0.0;
  for (std::size_t i = 0; i + 1 < br.size(); ++i) {
    const Real u = br[i], v = br[i + 1];
    const Real m = 0.5L * (u + v);
    const Real sm = std::sqrt(std::max(Real(0), (r - m) * (r + m)));
    if (std::min(y1, sm) <= std::max(y0, -sm)) continue;
    const Real chord = chord_antiderivative(v, r) - chord_antiderivative(u, r);
    const Real top = y1 < sm ? y1 * (v - u) : chord;
    const Real bot = y0 > -sm ? y0 * (v - u) : -chord;
    area += top - bot;
  }
  return static_cast<double>(area);
}

Matrix2d rotation(double t) {
  Matrix2d R;
  R << std::cos(t), -std::sin(t), std::sin(t), std::cos(t);
  return R;
}

// Semi-analytic coverage of pixel (x, y) by ellipse {|A^{-1}(p - c)| <= 1}: for `rows`
// horizontal lines through the pixel, the exact chord of the ellipse clipped to the pixel's
// columns; midpoint rule across the lines.
double row_integrated_coverage(Vector2d c, const Matrix2d& A, int x, int y, int rows) {
  // Points p with (p - c)^T Q (p - c) <= 1, Q = A^{-T} A^{-1}.
  const Matrix2d Ai = A.inverse();
  const Matrix2d Q = Ai.transpose() * Ai;
  double sum = 0.0;
  for (int i = 0; i < rows; ++i) {
    const double dy = y - 0.5 + (i + 0.5) / rows - c.y();
    // Q00 dx² + 2 Q01 dx dy + Q11 dy² - 1 = 0
    const double qa = Q(0, 0), qb = 2.0 * Q(0, 1) * dy, qc = Q(1, 1) * dy * dy - 1.0;
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc <= 0.0) continue;
    const double sq = std::sqrt(disc);
    const double xl = c.x() + (-qb - sq) / (2.0 * qa);
    const double xr = c.x() + (-qb + sq) / (2.0 * qa);
    sum += std::max(0.0, std::min(xr, x + 0.5) - std::max(xl, x - 0.5));
  }
  return sum / rows;
}

// Row-integrated area of disk ∩ convex polygon (exact interval per line, midpoint rule).
double row_integrated_polygon_disk(Vector2d c, double r, const std::vector<Vector2d>& poly, int rows) {
  double ymin = 1e300, ymax = -1e300;
  for (const Vector2d& p : poly) {
    ymin = std::min(ymin, p.y());
    ymax = std::max(ymax, p.y());
  }
  ymin = std::max(ymin, c.y() - r);
  ymax = std::min(ymax, c.y() + r);
  if (ymin >= ymax) return 0.0;
  const double dy = (ymax - ymin) / rows;
  double sum = 0.0;
  for (int i = 0; i < rows; ++i) {
    const double y = ymin + (i + 0.5) * dy;
    double lo = -1e300, hi = 1e300;
    // polygon interval on this line
    double plo = 1e300, phi = -1e300;
    for (std::size_t k = 0; k < poly.size(); ++k) {
      const Vector2d a = poly[k], b = poly[(k + 1) % poly.size()];
      if ((a.y() - y) * (b.y() - y) > 0.0 || a.y() == b.y()) continue;
      const double t = (y - a.y()) / (b.y() - a.y());
      const double xx = a.x() + t * (b.x() - a.x());
      plo = std::min(plo, xx);
      phi = std::max(phi, xx);
    }
    if (plo > phi) continue;
    const double h = std::sqrt(std::max(0.0, r * r - (y - c.y()) * (y - c.y())));
    lo = std::max(plo, c.x() - h);
    hi = std::min(phi, c.x() + h);
    sum += std::max(0.0, hi - lo);
  }
  return sum * dy;
}

double polygon_perimeter(const std::vector<Vector2d>& poly) {
  double s = 0.0;
  for (std::size_t k = 0; k < poly.size(); ++k) s += (poly[(k + 1) % poly.size()] - poly[k]).norm();
  return s;
}

TEST(EllipseCoverage, CircleMatchesAnalyticDiskSquare) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (double r : {0.3, 0.9, 3.3, 20.0, 157.25}) {
    // Both sides are exact. The implementation's rounding is ~1e-16 relative to the pixel,
    // times ~r for the conditioning of the input position in the unit-disk frame; the
    // reference's antiderivatives have terms ~r², exact enough in long double, but only to
    // ~4e-16 r² in plain double.
    const double tol = kExtendedReference ? 2e-15 * std::max(1.0, r) : 4e-15 * std::max(1.0, r * r);
    for (int trial = 0; trial < 3; ++trial) {
      const double cx = 300.0 + u(rng);
      const double cy = 200.0 + u(rng);
      const Vector2d c(cx, cy);
      const Matrix2d A = r * Matrix2d::Identity();
      double max_err = 0.0;
      const int lo_x = static_cast<int>(std::floor(c.x() - r - 1)), hi_x = static_cast<int>(std::ceil(c.x() + r + 1));
      const int lo_y = static_cast<int>(std::floor(c.y() - r - 1)), hi_y = static_cast<int>(std::ceil(c.y() + r + 1));
      for (int y = lo_y; y <= hi_y; ++y) {
        for (int x = lo_x; x <= hi_x; ++x) {
          const double got = ellipse_pixel_coverage(c, A, x, y);
          const double want = reference_disk_rect(c, r, x - 0.5, x + 0.5, y - 0.5, y + 0.5);
          max_err = std::max(max_err, std::abs(got - want));
        }
      }
      EXPECT_LT(max_err, tol) << "r=" << r;
    }
  }
}

TEST(EllipseCoverage, AxisAlignedEllipseMatchesScaledDiskRectangle) {
  // diag(a, b) maps the pixel to the rectangle [(x-.5-cx)/a, ...] in the unit-disk frame.
  const Vector2d c(50.37, 41.81);
  const double a = 17.3, b = 6.1;
  Matrix2d A = Matrix2d::Zero();
  A(0, 0) = a;
  A(1, 1) = b;
  double max_err = 0.0;
  for (int y = 30; y <= 54; ++y) {
    for (int x = 30; x <= 70; ++x) {
      const double got = ellipse_pixel_coverage(c, A, x, y);
      const double want = a * b *
                          reference_disk_rect(Vector2d::Zero(), 1.0, (x - 0.5 - c.x()) / a, (x + 0.5 - c.x()) / a,
                                              (y - 0.5 - c.y()) / b, (y + 0.5 - c.y()) / b);
      max_err = std::max(max_err, std::abs(got - want));
    }
  }
  // Exact against exact; ab ~ 100 amplifies the unit-frame rounding (~1e-16).
  EXPECT_LT(max_err, 1e-13);
}

TEST(EllipseCoverage, TotalCoverageIsPiAB) {
  struct Case {
    double a, b, theta;
    Vector2d c;
  };
  const Case cases[] = {{20.0, 20.0, 0.0, {100.3, 90.7}},     {25.0, 12.0, kPi / 6, {80.41, 77.02}},
                        {3.2, 1.7, 1.1, {20.5, 20.5}},        {0.6, 0.4, -0.3, {10.2, 10.9}},
                        {140.0, 35.5, 2.3, {400.123, 300.987}}, {1000.0, 999.0, 0.77, {1500.25, 1500.75}}};
  for (const Case& k : cases) {
    const Matrix2d R = rotation(k.theta);
    const Matrix2d A = R * Eigen::Vector2d(k.a, k.b).asDiagonal() * R.transpose();
    const int m = static_cast<int>(std::ceil(k.a)) + 2;
    const int cx = static_cast<int>(std::lround(k.c.x())), cy = static_cast<int>(std::lround(k.c.y()));
    double total = 0.0;
    for (int y = cy - m; y <= cy + m; ++y) {
      for (int x = cx - m; x <= cx + m; ++x) total += ellipse_pixel_coverage(k.c, A, x, y);
    }
    // Exact per pixel (~1e-15 each); summed over up to ~6e3 boundary pixels plus ~3e6
    // interior ones (exactly 1): 1e-10 relative leaves ample room for rounding.
    EXPECT_NEAR(total, kPi * k.a * k.b, 1e-10 * kPi * k.a * k.b) << "a=" << k.a << " b=" << k.b;
  }
}

TEST(EllipseCoverage, RotatedEllipseMatchesRowIntegration) {
  const Vector2d c(40.29, 37.66);
  const double a = 25.0, b = 12.0, theta = kPi / 6;
  const Matrix2d R = rotation(theta);
  const Matrix2d A = R * Eigen::Vector2d(a, b).asDiagonal() * R.transpose();
  const int rows = 4096;
  double max_err = 0.0;
  int boundary = 0;
  for (int y = 10; y <= 66; ++y) {
    for (int x = 10; x <= 70; ++x) {
      const double got = ellipse_pixel_coverage(c, A, x, y);
      if (got > 0.0 && got < 1.0) ++boundary;
      const double want = row_integrated_coverage(c, A, x, y, rows);
      max_err = std::max(max_err, std::abs(got - want));
    }
  }
  EXPECT_GT(boundary, 100);
  // Midpoint rule across 4096 lines: O(rows^-2) where the chord is smooth, O(rows^-1.5)
  // (~4e-6) at the ellipse's horizontal tangents.
  EXPECT_LT(max_err, 1e-5);
}

TEST(EllipseCoverage, SameEllipseAnyMatrix) {
  // A, A R (any rotation) and A diag(1, -1) describe the same point set.
  const Vector2d c(30.4, 28.9);
  const Matrix2d R = rotation(0.4);
  const Matrix2d A = R * Eigen::Vector2d(9.0, 4.5).asDiagonal() * R.transpose();
  Matrix2d flip = Matrix2d::Identity();
  flip(1, 1) = -1.0;
  const Matrix2d B = A * rotation(1.234);
  const Matrix2d C = A * flip;
  double max_err = 0.0;
  for (int y = 15; y <= 45; ++y) {
    for (int x = 15; x <= 45; ++x) {
      const double v = ellipse_pixel_coverage(c, A, x, y);
      max_err = std::max(max_err, std::abs(v - ellipse_pixel_coverage(c, B, x, y)));
      max_err = std::max(max_err, std::abs(v - ellipse_pixel_coverage(c, C, x, y)));
    }
  }
  EXPECT_LT(max_err, 1e-13);  // exact up to rounding of the different unit-frame polygons
}

TEST(EllipseCoverage, PixelsFullyInsideAndOutside) {
  const Vector2d c(20.5, 20.5);
  const Matrix2d R = rotation(0.3);
  const Matrix2d A = R * Eigen::Vector2d(8.0, 5.0).asDiagonal() * R.transpose();
  EXPECT_EQ(ellipse_pixel_coverage(c, A, 20, 20), 1.0);
  EXPECT_EQ(ellipse_pixel_coverage(c, A, 22, 21), 1.0);
  EXPECT_EQ(ellipse_pixel_coverage(c, A, 0, 0), 0.0);
  EXPECT_EQ(ellipse_pixel_coverage(c, A, 40, 20), 0.0);
  EXPECT_EQ(ellipse_pixel_coverage(c, A, 20, 35), 0.0);
  // Degenerate matrix: no area.
  EXPECT_EQ(ellipse_pixel_coverage(c, Matrix2d::Zero(), 20, 20), 0.0);
  // A tiny ellipse strictly inside one pixel covers its area.
  const Matrix2d small = 0.1 * Matrix2d::Identity();
  EXPECT_NEAR(ellipse_pixel_coverage(Vector2d(3.1, 2.9), small, 3, 3), kPi * 0.01, 1e-16);
  EXPECT_EQ(ellipse_pixel_coverage(Vector2d(3.1, 2.9), small, 4, 3), 0.0);
}

TEST(EllipseCoverage, GradientMatchesFiniteDifferences) {
  const Vector2d c(30.37, 29.81);
  const Matrix2d R = rotation(0.7);
  Matrix2d As = R * Eigen::Vector2d(11.0, 6.5).asDiagonal() * R.transpose();
  Matrix2d Ag = As * rotation(0.3);  // general (non-symmetric) matrix
  Matrix2d An = As;                  // negative determinant
  An.col(1) *= -1.0;
  for (const Matrix2d& A : {As, Ag, An}) {
    const Matrix2d M = A.inverse();
    double max_err = 0.0;
    int checked = 0;
    for (int y = 15; y <= 45; ++y) {
      for (int x = 15; x <= 45; ++x) {
        const double v = ellipse_pixel_coverage(c, A, x, y);
        if (v <= 0.0 || v >= 1.0) continue;
        ++checked;
        Vector2d dc;
        Matrix2d dA;
        const Vector2d q = M * (Vector2d(x, y) - c);
        const double v2 = circlecal::coverage::detail::ellipse_coverage_unit_frame(q, M, A, &dc, &dA);
        EXPECT_NEAR(v2, v, 1e-14);
        const double step = 1e-6;
        for (int i = 0; i < 2; ++i) {
          Vector2d e = Vector2d::Zero();
          e[i] = step;
          const double fd =
              (ellipse_pixel_coverage(c + e, A, x, y) - ellipse_pixel_coverage(c - e, A, x, y)) / (2 * step);
          max_err = std::max(max_err, std::abs(fd - dc[i]));
        }
        for (int i = 0; i < 2; ++i) {
          for (int j = 0; j < 2; ++j) {
            Matrix2d E = Matrix2d::Zero();
            E(i, j) = step;
            const double fd =
                (ellipse_pixel_coverage(c, A + E, x, y) - ellipse_pixel_coverage(c, A - E, x, y)) / (2 * step);
            max_err = std::max(max_err, std::abs(fd - dA(i, j)));
          }
        }
      }
    }
    EXPECT_GT(checked, 50);
    // Central differences with step 1e-6: rounding ~1e-16/1e-6 = 1e-10, truncation
    // ~step^2 elsewhere and O(step) where a pixel corner crosses the outline (the coverage
    // is only C1 there); measured ~3e-9.
    EXPECT_LT(max_err, 1e-7);
  }
}

TEST(DiskConvexPolygon, SquareMatchesAnalyticDiskRectangle) {
  const Vector2d c(1.3, -0.4);
  for (double r : {0.2, 0.8, 1.7, 5.0}) {
    for (double x0 : {-1.0, 0.5, 1.9}) {
      const double x1 = x0 + 1.3, y0 = -0.9, y1 = 0.6;
      const std::vector<Vector2d> sq = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
      const std::vector<Vector2d> sq_cw = {{x0, y0}, {x0, y1}, {x1, y1}, {x1, y0}};
      const double want = reference_disk_rect(c, r, x0, x1, y0, y1);
      EXPECT_NEAR(disk_convex_polygon_area(c, r, sq), want, 1e-14);  // exact vs exact
      EXPECT_NEAR(disk_convex_polygon_area(c, r, sq_cw), want, 1e-14);
    }
  }
}

TEST(DiskConvexPolygon, RandomConvexPolygonsMatchRowIntegration) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ang(0.0, 2 * kPi);
  std::uniform_real_distribution<double> rad(0.5, 3.0);
  for (int trial = 0; trial < 12; ++trial) {
    // Convex polygon: points on an ellipse at sorted random angles.
    const int n = 3 + trial % 6;
    std::vector<double> t(n);
    for (double& v : t) v = ang(rng);
    std::sort(t.begin(), t.end());
    const double ea = rad(rng), eb = rad(rng), rot = ang(rng);
    const Matrix2d R = rotation(rot);
    std::vector<Vector2d> poly;
    for (double v : t) poly.push_back(R * Vector2d(ea * std::cos(v), eb * std::sin(v)) + Vector2d(0.2, -0.1));
    const double cx = rad(rng) - 1.7;
    const double cy = rad(rng) - 1.7;
    const Vector2d c(cx, cy);
    const double r = rad(rng);
    const double got = disk_convex_polygon_area(c, r, poly);
    const int rows = 200000;
    const double want = row_integrated_polygon_disk(c, r, poly, rows);
    // Midpoint rule across lines: the error is concentrated at kinks (vertices, circle
    // crossings and tangents), each O(h^1.5 * size) with h = extent / rows ~ 1e-5.
    EXPECT_NEAR(got, want, 1e-7 * (1.0 + polygon_perimeter(poly))) << "trial " << trial;
    std::vector<Vector2d> rev(poly.rbegin(), poly.rend());
    EXPECT_NEAR(disk_convex_polygon_area(c, r, rev), got, 1e-14);  // orientation-free
  }
}

TEST(DiskConvexPolygon, ContainmentCases) {
  // Polygon inside the disk: its own area; disk inside the polygon: pi r^2.
  const std::vector<Vector2d> tri = {{0.1, 0.0}, {0.5, 0.2}, {0.0, 0.4}};
  const double tri_area = 0.5 * std::abs((0.5 - 0.1) * (0.4 - 0.0) - (0.0 - 0.1) * (0.2 - 0.0));
  EXPECT_NEAR(disk_convex_polygon_area(Vector2d(0.2, 0.2), 2.0, tri), tri_area, 1e-15);
  const std::vector<Vector2d> big = {{-10, -10}, {10, -10}, {10, 10}, {-10, 10}};
  EXPECT_NEAR(disk_convex_polygon_area(Vector2d(1.0, -2.0), 3.0, big), kPi * 9.0, 1e-13);
  EXPECT_NEAR(disk_convex_polygon_area(Vector2d(50.0, 0.0), 3.0, big), 0.0, 1e-13);
  EXPECT_EQ(disk_convex_polygon_area(Vector2d(0.0, 0.0), 3.0, {{0, 0}, {1, 1}}), 0.0);  // not a polygon
}

}  // namespace

// The ellipse coverage's fast path (lib/src/geometry/ellipse_coverage.cpp, pixel_arc_sums):
// a mapped pixel small against the unit circle has each run of outside pieces summed as one
// sector, and one that no edge meets is skipped. Checked here against the piece-by-piece
// disk ∩ polygon area on the same mapped pixel, and the derivatives against central
// differences, on boundary pixels of ellipses from 2 to 300 px, any tilt and centre.

#include "geometry/coverage.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace {

using circlecal::coverage::disk_convex_polygon_area;
using circlecal::coverage::ellipse_pixel_coverage;
using circlecal::coverage::detail::ellipse_coverage_unit_frame;
using Eigen::Matrix2d;
using Eigen::Vector2d;

Matrix2d random_ellipse(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> log_a(std::log(2.0), std::log(300.0)), ratio(0.3, 1.0), angle(0.0, 3.2);
  const double a = std::exp(log_a(rng)), b = a * ratio(rng), t = angle(rng);
  Matrix2d R;
  R << std::cos(t), -std::sin(t), std::sin(t), std::cos(t);
  return R * Vector2d(a, b).asDiagonal() * R.transpose();
}

// The pixel's coverage from the piece-by-piece disk ∩ polygon area in the unit frame.
double reference_coverage(const Vector2d& c, const Matrix2d& A, int x, int y) {
  const Matrix2d M = A.inverse();
  std::vector<Vector2d> corners;
  for (const Vector2d& d : {Vector2d(-0.5, -0.5), Vector2d(0.5, -0.5), Vector2d(0.5, 0.5), Vector2d(-0.5, 0.5)})
    corners.push_back(M * (Vector2d(x, y) + d - c));
  return std::abs(A.determinant()) * disk_convex_polygon_area(Vector2d::Zero(), 1.0, corners);
}

TEST(CoverageRuns, BoundaryPixelsMatchThePieceByPieceArea) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> frac(0.0, 1.0);
  int checked = 0;
  for (int e = 0; e < 60; ++e) {
    const Matrix2d A = random_ellipse(rng);
    const Vector2d c(400.0 + frac(rng), 400.0 + frac(rng));
    const Matrix2d M = A.inverse();
    const double reach = std::max(A.row(0).norm(), A.row(1).norm()) + 2.0;
    // Every boundary pixel of small ellipses, a sample of them on large ones.
    const int step = std::max(1, static_cast<int>(reach / 20.0));
    for (int y = static_cast<int>(c.y() - reach); y <= static_cast<int>(c.y() + reach); y += step) {
      for (int x = static_cast<int>(c.x() - reach); x <= static_cast<int>(c.x() + reach); ++x) {
        const double v = ellipse_pixel_coverage(c, A, x, y);
        const Vector2d q = M * (Vector2d(x, y) - c);
        if (std::abs(q.norm() - 1.0) > 2.0 / std::min(A.norm(), 10.0)) continue;  // far from the outline
        const double ref = reference_coverage(c, A, x, y);
        EXPECT_NEAR(v, std::clamp(ref, 0.0, 1.0), 1e-12) << "pixel " << x << ", " << y << " of ellipse " << e;
        Vector2d dc;
        Matrix2d dA;
        const double v2 = ellipse_coverage_unit_frame(q, M, A, &dc, &dA);
        EXPECT_NEAR(v2, v, 1e-14);
        if (v > 0.0 && v < 1.0) ++checked;
      }
    }
  }
  EXPECT_GT(checked, 2000);
}

TEST(CoverageRuns, DerivativesMatchFiniteDifferencesOnSmallAndLargeEllipses) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> frac(0.0, 1.0);
  double max_err = 0.0;
  int checked = 0;
  for (int e = 0; e < 20; ++e) {
    const Matrix2d A = random_ellipse(rng);
    const Vector2d c(400.0 + frac(rng), 400.0 + frac(rng));
    const Matrix2d M = A.inverse();
    // Pixels along a ray through the outline, at 16 angles.
    for (int k = 0; k < 16; ++k) {
      const double t = 0.39 * k + 0.1;
      const Vector2d p = c + A * Vector2d(std::cos(t), std::sin(t));
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = static_cast<int>(std::lround(p.x())) + dx, y = static_cast<int>(std::lround(p.y()));
        const double v = ellipse_pixel_coverage(c, A, x, y);
        if (v <= 0.0 || v >= 1.0) continue;
        Vector2d dc;
        Matrix2d dA;
        ellipse_coverage_unit_frame(M * (Vector2d(x, y) - c), M, A, &dc, &dA);
        const double h = 1e-6;
        for (int i = 0; i < 2; ++i) {
          Vector2d d = Vector2d::Zero();
          d[i] = h;
          const double fd = (ellipse_pixel_coverage(c + d, A, x, y) - ellipse_pixel_coverage(c - d, A, x, y)) / (2 * h);
          max_err = std::max(max_err, std::abs(fd - dc[i]));
          for (int j = 0; j < 2; ++j) {
            Matrix2d E = Matrix2d::Zero();
            E(i, j) = h;
            const double fa = (ellipse_pixel_coverage(c, A + E, x, y) - ellipse_pixel_coverage(c, A - E, x, y)) / (2 * h);
            max_err = std::max(max_err, std::abs(fa - dA(i, j)));
          }
        }
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 300);
  EXPECT_LT(max_err, 1e-6);  // central differences, step 1e-6 (see EllipseCoverage.GradientMatches...)
}

// A pixel large against the ellipse (the general path) and one straddling a tiny ellipse.
TEST(CoverageRuns, PixelsLargeAgainstTheEllipseTakeTheGeneralPath) {
  const Matrix2d A = 0.6 * Matrix2d::Identity();
  for (const Vector2d& c : {Vector2d(3.0, 3.0), Vector2d(3.5, 3.2), Vector2d(3.45, 2.9)}) {
    double total = 0.0;
    for (int y = 1; y <= 5; ++y)
      for (int x = 1; x <= 5; ++x) {
        const double v = ellipse_pixel_coverage(c, A, x, y);
        EXPECT_NEAR(v, std::clamp(reference_coverage(c, A, x, y), 0.0, 1.0), 1e-14);
        total += v;
      }
    EXPECT_NEAR(total, 3.14159265358979323846 * 0.36, 1e-13);
  }
}

}  // namespace

// Exact coverage geometry: analytic disk/rectangle areas and the polygon rasteriser.
#include "geometry/coverage.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace {

using circlecal::coverage::accumulate_polygon_coverage;
using circlecal::coverage::disk_pixel_coverage;
using circlecal::coverage::disk_rectangle_area;
using circlecal::coverage::polygon_centroid;
using circlecal::coverage::polygon_signed_area;
using Eigen::Vector2d;

constexpr double kPi = 3.14159265358979323846;

// Brute force: midpoint rule in x of the exact clipped chord height with n steps.
double brute_force_area(const Vector2d& c, double r, double x0, double x1, double y0, double y1, int n) {
  const double dx = (x1 - x0) / n;
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = x0 + (i + 0.5) * dx;
    const double u = x - c.x();
    if (std::abs(u) >= r) continue;
    const double s = std::sqrt(r * r - u * u);
    const double top = std::min(y1, c.y() + s);
    const double bottom = std::max(y0, c.y() - s);
    if (top > bottom) sum += top - bottom;
  }
  return sum * dx;
}

// Area of the circular segment beyond a line at distance d from the centre.
double segment_area(double r, double d) {
  if (d >= r) return 0.0;
  return r * r * std::acos(d / r) - d * std::sqrt(r * r - d * d);
}

TEST(DiskRectangleArea, ClosedFormCases) {
  // Tolerance: a handful of roundings of values of size r^2.
  const Vector2d c(0.3, -0.7);
  for (double r : {1e-6, 0.01, 0.3, 1.0, 7.5, 80.0}) {
    const double tol = 1e-14 * std::max(1.0, r * r);
    const double big = 10.0 * r + 10.0;
    EXPECT_NEAR(disk_rectangle_area(c, r, -big, big, -big, big), kPi * r * r, tol) << r;
    // Half, quarter.
    EXPECT_NEAR(disk_rectangle_area(c, r, c.x(), big, -big, big), 0.5 * kPi * r * r, tol) << r;
    EXPECT_NEAR(disk_rectangle_area(c, r, -big, c.x(), -big, c.y()), 0.25 * kPi * r * r, tol) << r;
    // Tangent rectangles touch in one point: zero (up to the sliver of a rounded edge
    // position, (1 ulp)^1.5 r^0.5).
    EXPECT_NEAR(disk_rectangle_area(c, r, c.x() + r, c.x() + r + 1.0, -big, big), 0.0, tol) << r;
    EXPECT_NEAR(disk_rectangle_area(c, r, -big, big, c.y() - r - 1.0, c.y() - r), 0.0, tol) << r;
    // Tangent from inside: the whole disk.
    EXPECT_NEAR(disk_rectangle_area(c, r, c.x() - r, c.x() + r, c.y() - r, c.y() + r), kPi * r * r, tol) << r;
    // Circular segments cut by one edge, and by two parallel edges.
    for (double f : {-0.9, -0.3, 0.0, 0.25, 0.99}) {
      const double d = f * r;
      EXPECT_NEAR(disk_rectangle_area(c, r, c.x() + d, big, -big, big), segment_area(r, d), tol)
          << r << " " << f;
      EXPECT_NEAR(disk_rectangle_area(c, r, -big, big, c.y() + d, big), segment_area(r, d), tol) << r << " " << f;
      if (f > -0.5) {  // band between two chords
        EXPECT_NEAR(disk_rectangle_area(c, r, -big, big, c.y() - 0.5 * r, c.y() + d),
                    segment_area(r, -0.5 * r) - segment_area(r, d), tol)
            << r << " " << f;
      }
    }
  }
  // Empty rectangles.
  EXPECT_EQ(disk_rectangle_area(c, 1.0, 0.0, 0.0, -5.0, 5.0), 0.0);
  EXPECT_EQ(disk_rectangle_area(c, 1.0, 1.0, 0.0, -5.0, 5.0), 0.0);
  EXPECT_EQ(disk_rectangle_area(c, 0.0, -5.0, 5.0, -5.0, 5.0), 0.0);
}

TEST(DiskRectangleArea, MatchesBruteForceIntegration) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    const double r = std::exp(std::log(0.05) + u(rng) * (std::log(60.0) - std::log(0.05)));
    const double cx = u(rng) * 4.0 - 2.0;
    const double cy = u(rng) * 4.0 - 2.0;
    const Vector2d c(cx, cy);
    // Rectangles around the disk's boundary (pixel-sized and larger).
    const double size = (trial % 3 == 0) ? 1.0 : u(rng) * 2.0 * r + 0.1;
    const double ang = u(rng) * 2.0 * kPi;
    const double rho = r * (0.5 + u(rng));
    const double x0 = c.x() + rho * std::cos(ang) - 0.5 * size;
    const double y0 = c.y() + rho * std::sin(ang) - 0.5 * size;
    const double x1 = x0 + size, y1 = y0 + size * (0.5 + u(rng));
    const double exact = disk_rectangle_area(c, r, x0, x1, y0, y1);
    // The midpoint rule on a chord height with square-root ends errs by O(r^0.5 h^1.5)
    // per end (four ends at most) plus O(width h^2 / r) on the smooth part.
    double prev_err = 0.0;
    for (int n : {2000, 32000}) {
      const double h = (x1 - x0) / n;
      const double tol = 4.0 * std::sqrt(r) * std::pow(h, 1.5) + (x1 - x0) * h * h / r + 1e-12;
      const double err = std::abs(brute_force_area(c, r, x0, x1, y0, y1, n) - exact);
      EXPECT_LE(err, tol) << "trial " << trial << " n " << n << " r " << r;
      if (n == 32000 && prev_err > 1e-9) {
        EXPECT_LT(err, prev_err) << "trial " << trial;
      }
      prev_err = err;
    }
  }
}

TEST(DiskPixelCoverage, SumsToDiskArea) {
  // Tolerance 1e-9: the sum of ~10^4 pixel areas each exact to ~1e-14.
  for (double r : {0.3, 0.5, 1.0, 2.7, 15.0, 80.0}) {
    for (const Vector2d& c : {Vector2d(0.0, 0.0), Vector2d(0.5, 0.5), Vector2d(0.123, -0.377), Vector2d(0.5, 0.0)}) {
      const int n = static_cast<int>(std::ceil(r)) + 2;
      double sum = 0.0;
      for (int y = -n; y <= n; ++y)
        for (int x = -n; x <= n; ++x) {
          const double v = disk_pixel_coverage(c, r, x, y);
          ASSERT_GE(v, 0.0);
          ASSERT_LE(v, 1.0);
          sum += v;
        }
      EXPECT_NEAR(sum, kPi * r * r, 1e-9) << "r " << r << " c " << c.transpose();
    }
  }
}

std::vector<Vector2d> star_polygon(std::mt19937_64& rng, const Vector2d& c, double r_min, double r_max, int n) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vector2d> p;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * kPi * i / n;
    const double r = r_min + (r_max - r_min) * u(rng);
    p.emplace_back(c.x() + r * std::cos(a), c.y() + r * std::sin(a));
  }
  return p;
}

TEST(PolygonArea, KnownShapes) {
  const std::vector<Vector2d> sq = {{0, 0}, {2, 0}, {2, 3}, {0, 3}};
  EXPECT_DOUBLE_EQ(polygon_signed_area(sq), 6.0);
  std::vector<Vector2d> rev(sq.rbegin(), sq.rend());
  EXPECT_DOUBLE_EQ(polygon_signed_area(rev), -6.0);
  EXPECT_NEAR((polygon_centroid(sq) - Vector2d(1.0, 1.5)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((polygon_centroid(rev) - Vector2d(1.0, 1.5)).norm(), 0.0, 1e-15);
  // Triangle far from the origin: centroid = vertex mean (tolerance: rounding at 1e6).
  const std::vector<Vector2d> tri = {{1e6 + 0.0, 2e6}, {1e6 + 3.0, 2e6 + 0.5}, {1e6 + 1.0, 2e6 + 4.0}};
  const Vector2d mean = (tri[0] + tri[1] + tri[2]) / 3.0;
  EXPECT_NEAR((polygon_centroid(tri) - mean).norm(), 0.0, 1e-9);
  EXPECT_NEAR(polygon_signed_area(tri), 0.5 * (3.0 * 4.0 - 0.5 * 1.0), 1e-9);
}

TEST(PolygonCoverage, SumEqualsAreaBothOrientations) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 100; ++trial) {
    const double cx = 20.0 + u(rng) * 10.0;
    const double cy = 18.0 + u(rng) * 10.0;
    const Vector2d c(cx, cy);
    const int n = 3 + static_cast<int>(u(rng) * 200);
    const double r_inner = 0.2 + u(rng) * 3.0;
    const double r_outer = 4.0 + u(rng) * 12.0;
    std::vector<Vector2d> poly = star_polygon(rng, c, r_inner, r_outer, n);
    if (trial % 2) std::reverse(poly.begin(), poly.end());
    const int x0 = 2, y0 = 1, w = 50, h = 47;
    std::vector<double> cov(static_cast<std::size_t>(w) * h, 0.0);
    accumulate_polygon_coverage(poly, x0, y0, w, h, &cov);
    double sum = 0.0;
    for (double v : cov) {
      // Per-pixel values are fractions (up to rounding).
      ASSERT_GE(v, -1e-12);
      ASSERT_LE(v, 1.0 + 1e-12);
      sum += v;
    }
    // Tolerance 1e-9: ~2500 pixels, each exact up to a few roundings.
    EXPECT_NEAR(sum, std::abs(polygon_signed_area(poly)), 1e-9) << trial;
  }
}

TEST(PolygonCoverage, TriangleExactValues) {
  // Right triangle (0,0)-(2,0)-(0,2) in corner coordinates, i.e. pixel-square edges at
  // -0.5, 0.5, 1.5: pixel (0,0) [-0.5,0.5]^2 shifted so the triangle corner is at (-0.5,-0.5).
  const std::vector<Vector2d> tri = {{-0.5, -0.5}, {1.5, -0.5}, {-0.5, 1.5}};
  std::vector<double> cov(4, 0.0);
  accumulate_polygon_coverage(tri, 0, 0, 2, 2, &cov);
  EXPECT_NEAR(cov[0], 1.0, 1e-15);  // pixel (0,0) fully inside
  EXPECT_NEAR(cov[1], 0.5, 1e-15);  // halves cut by the hypotenuse
  EXPECT_NEAR(cov[2], 0.5, 1e-15);
  EXPECT_NEAR(cov[3], 0.0, 1e-15);
}

TEST(PolygonCoverage, ClipsToWindow) {
  // A rectangle polygon sticking out of the window on every side: coverage = the clipped area.
  const std::vector<Vector2d> rect = {{-3.2, -2.7}, {12.9, -2.7}, {12.9, 8.4}, {-3.2, 8.4}};
  const int x0 = 0, y0 = 0, w = 10, h = 6;
  std::vector<double> cov(static_cast<std::size_t>(w) * h, 0.0);
  accumulate_polygon_coverage(rect, x0, y0, w, h, &cov);
  for (double v : cov) EXPECT_NEAR(v, 1.0, 1e-12);
  // Partial: a diamond cut by the window's left and top edges.
  const std::vector<Vector2d> diamond = {{0.0, -4.0}, {4.0, 0.0}, {0.0, 4.0}, {-4.0, 0.0}};
  std::vector<double> c2(64, 0.0);
  accumulate_polygon_coverage(diamond, 0, 0, 8, 8, &c2);
  double sum = 0.0;
  for (double v : c2) sum += v;
  // Inside the window x, y >= -0.5: the diamond's part x, y >= -0.5. By symmetry of the
  // diamond: area of |x|+|y|<=4 restricted to x>=-0.5, y>=-0.5 = quarter + 2 strips + corner square.
  const double quarter = 8.0;               // triangle x,y >= 0
  const double strip = 0.5 * (4.0 + 3.5) * 0.5;  // -0.5<=x<=0, y>=0: trapezoid, heights 4 and 3.5
  const double corner = 0.25;               // -0.5<=x,y<=0
  EXPECT_NEAR(sum, quarter + 2.0 * strip + corner, 1e-12);
}

TEST(PolygonCoverage, CirclePolygonMatchesDiskWithinSagitta) {
  for (double r : {0.7, 3.3, 14.0}) {
    const Vector2d c(10.27, 9.61);
    const int n = 4000;
    const double sagitta = r * (1.0 - std::cos(kPi / n));
    std::vector<Vector2d> poly;
    for (int i = 0; i < n; ++i)
      poly.emplace_back(c.x() + r * std::cos(2.0 * kPi * i / n), c.y() + r * std::sin(2.0 * kPi * i / n));
    const int w = 40, h = 40;
    std::vector<double> cov(static_cast<std::size_t>(w) * h, 0.0);
    accumulate_polygon_coverage(poly, -5, -5, w, h, &cov);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const double disk = disk_pixel_coverage(c, r, x - 5, y - 5);
        const double p = cov[static_cast<std::size_t>(y) * w + x];
        // The crescents between chords and arc are < sagitta thick; the arc inside one pixel
        // is shorter than 4 px, so the per-pixel difference is below 4 sagitta.
        EXPECT_LE(std::abs(p - disk), 4.0 * sagitta + 1e-13) << r << " " << x << " " << y;
        EXPECT_LE(p, disk + 1e-13);  // the inscribed polygon lies inside the disk
      }
  }
}

}  // namespace

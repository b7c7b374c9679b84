// Ground-truth renderer: noise, quantisation, blur, disks, grid views and pose sampling.
#include <circlecal/synth.hpp>

#include "geometry/coverage.hpp"
#include "synth/render_internal.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <numeric>

namespace {

using namespace circlecal;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;

CameraIntrinsics pinhole_camera(int w = 1280, int h = 1024, double f = 1000.0) {
  CameraIntrinsics c;
  c.model = CameraModel::pinhole;
  c.width = w;
  c.height = h;
  c.params = {f, f, (w - 1) / 2.0, (h - 1) / 2.0};
  return c;
}

GridSpec symmetric_grid(int cols, int rows, double spacing, double radius) {
  GridSpec g;
  g.kind = GridKind::symmetric;
  g.cols = cols;
  g.rows = rows;
  g.spacing_m = spacing;
  g.radius_m = radius;
  return g;
}

// Fronto-parallel pose with the grid's centre on the optical axis at distance z.
Pose centered_pose(const GridSpec& g, double z, const Eigen::Vector3d& rotation = Eigen::Vector3d::Zero()) {
  const auto pts = grid_object_points(g);
  Vector3d lo = pts[0], hi = pts[0];
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  Pose pose;
  pose.rotation_rad = rotation;
  pose.translation_m = Vector3d(0, 0, z) - rotation_matrix(rotation) * (0.5 * (lo + hi));
  return pose;
}

double sample_stddev(const std::vector<double>& v) {
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double ss = 0.0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / (v.size() - 1));
}

// ---------------------------------------------------------------------------------------

TEST(Noise, SigmaFromSnr) {
  EXPECT_DOUBLE_EQ(noise_sigma(20.0, 100.0), 10.0);
  EXPECT_NEAR(noise_sigma(40.0, 170.0), 1.7, 1e-12);
  EXPECT_NEAR(noise_sigma(0.0, 50.0), 50.0, 1e-12);
  EXPECT_EQ(noise_sigma(std::numeric_limits<double>::infinity(), 100.0), 0.0);
}

TEST(Noise, SampleSigmaAndDeterminism) {
  const GrayImage clean(400, 250, 100.0f);  // 1e5 pixels
  const double sigma = 5.0;
  GrayImage a = clean, b = clean, c = clean;
  add_gaussian_noise(&a, sigma, 42);
  add_gaussian_noise(&b, sigma, 42);
  add_gaussian_noise(&c, sigma, 43);
  std::vector<double> d(clean.pixels.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = double(a.pixels[i]) - clean.pixels[i];
  // 3%: the standard error of a sample sigma from 1e5 values is 0.22%.
  EXPECT_NEAR(sample_stddev(d), sigma, 0.03 * sigma);
  // Mean: standard error 5 / sqrt(1e5) = 0.016.
  EXPECT_NEAR(std::accumulate(d.begin(), d.end(), 0.0) / d.size(), 0.0, 0.1);
  EXPECT_EQ(a.pixels, b.pixels);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < d.size(); ++i) differ += a.pixels[i] != c.pixels[i];
  EXPECT_GT(differ, d.size() * 99 / 100);
  GrayImage z = clean;
  add_gaussian_noise(&z, 0.0, 42);
  EXPECT_EQ(z.pixels, clean.pixels);
}

TEST(Noise, RenderDiskNoiseFollowsSnr) {
  DiskRenderOptions o;
  o.width = 400;
  o.height = 250;
  o.center_px = {200.3, 120.8};
  o.radius_px = 60.0;
  o.dot_grey = 40.0;
  o.background_grey = 160.0;
  const GrayImage clean = render_disk(o);
  o.noise.snr_db = 30.0;
  o.noise.seed = 9;
  const GrayImage noisy = render_disk(o);
  std::vector<double> d(clean.pixels.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = double(noisy.pixels[i]) - clean.pixels[i];
  const double sigma = noise_sigma(30.0, 120.0);
  EXPECT_NEAR(sample_stddev(d), sigma, 0.03 * sigma);  // as above: 1e5 samples
  EXPECT_EQ(render_disk(o).pixels, noisy.pixels);
}

TEST(Quantize, Depths) {
  GrayImage img(6, 1);
  img.pixels = {12.4f, 12.6f, -3.0f, 300.0f, 254.7f, 0.2f};
  GrayImage u8 = img, u16 = img, f32 = img;
  quantize(&u8, SampleDepth::u8);
  EXPECT_EQ(u8.pixels, (std::vector<float>{12.f, 13.f, 0.f, 255.f, 255.f, 0.f}));
  quantize(&u16, SampleDepth::u16);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    const double expect = std::clamp(std::round(double(img.pixels[i]) * 257.0) / 257.0, 0.0, 255.0);
    EXPECT_NEAR(u16.pixels[i], expect, 1e-5) << i;  // float rounding of values <= 255
    // On the 1/257 lattice: (value * 257) is an integer up to float rounding.
    EXPECT_NEAR(u16.pixels[i] * 257.0, std::round(u16.pixels[i] * 257.0), 2e-3) << i;
  }
  quantize(&f32, SampleDepth::float32);
  EXPECT_EQ(f32.pixels, img.pixels);
}

// ---------------------------------------------------------------------------------------

TEST(RenderDisk, TotalCoverageIsDiskArea) {
  for (double r : {0.3, 0.5, 1.7, 6.0, 23.4, 80.0}) {
    for (const Vector2d& c : {Vector2d(100.0, 100.0), Vector2d(100.5, 100.5), Vector2d(100.27, 99.61)}) {
      const auto cov = synth_detail::disk_coverage_image(201, 201, c, r);
      const double sum = std::accumulate(cov.begin(), cov.end(), 0.0);
      // 1e-9: ~4e4 exact pixel areas summed.
      EXPECT_NEAR(sum, kPi * r * r, 1e-9) << r;
    }
  }
}

TEST(RenderDisk, CoverageCutByImageBorder) {
  auto segment = [](double r, double d) { return r * r * std::acos(d / r) - d * std::sqrt(r * r - d * d); };
  // Cut by the left border (x = -0.5): centre 3.7 px inside it.
  {
    const double r = 10.0;
    const auto cov = synth_detail::disk_coverage_image(100, 100, {3.2, 50.3}, r);
    EXPECT_NEAR(std::accumulate(cov.begin(), cov.end(), 0.0), kPi * r * r - segment(r, 3.7), 1e-9);
  }
  // Cut by the bottom border (y = 39.5) with the centre outside the image.
  {
    const double r = 25.0;
    const auto cov = synth_detail::disk_coverage_image(120, 40, {60.4, 44.5}, r);
    EXPECT_NEAR(std::accumulate(cov.begin(), cov.end(), 0.0), segment(r, 5.0), 1e-9);
  }
  // Corner cut: against the analytic rectangle area of the image.
  {
    const double r = 30.0;
    const Vector2d c(5.3, -7.9);
    const auto cov = synth_detail::disk_coverage_image(64, 48, c, r);
    EXPECT_NEAR(std::accumulate(cov.begin(), cov.end(), 0.0),
                coverage::disk_rectangle_area(c, r, -0.5, 63.5, -0.5, 47.5), 1e-9);
  }
}

TEST(RenderDisk, ImageIsCompositeOfCoverage) {
  DiskRenderOptions o;
  o.width = 50;
  o.height = 40;
  o.center_px = {20.3, 18.9};
  o.radius_px = 9.6;
  const GrayImage img = render_disk(o);
  const auto cov = synth_detail::disk_coverage_image(50, 40, o.center_px, o.radius_px);
  ASSERT_EQ(img.pixels.size(), cov.size());
  for (std::size_t i = 0; i < cov.size(); ++i)  // float precision of values <= 150
    EXPECT_NEAR(img.pixels[i], o.background_grey + (o.dot_grey - o.background_grey) * cov[i], 2e-5);
  o.depth = SampleDepth::u8;
  const GrayImage q = render_disk(o);
  for (float v : q.pixels) EXPECT_EQ(v, std::round(v));
}

void expect_symmetric(const std::vector<double>& cov, int n, double tol) {
  auto at = [&](int x, int y) { return cov[static_cast<std::size_t>(y) * n + x]; };
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      ASSERT_NEAR(at(x, y), at(n - 1 - x, y), tol) << x << " " << y;
      ASSERT_NEAR(at(x, y), at(x, n - 1 - y), tol) << x << " " << y;
      ASSERT_NEAR(at(x, y), at(y, x), tol) << x << " " << y;
    }
}

TEST(RenderDisk, SymmetricWhereGeometryIs) {
  // 1e-12: mirrored pixels compute the same exact area along different rounding paths.
  for (double r : {0.4, 3.0, 12.37, 28.0}) {
    expect_symmetric(synth_detail::disk_coverage_image(63, 63, {31.0, 31.0}, r), 63, 1e-12);  // pixel centre
    expect_symmetric(synth_detail::disk_coverage_image(64, 64, {31.5, 31.5}, r), 64, 1e-12);  // pixel corner
  }
  // The rendered (float) image too, to float rounding.
  DiskRenderOptions o;
  o.width = o.height = 63;
  o.center_px = {31.0, 31.0};
  o.radius_px = 17.3;
  const GrayImage img = render_disk(o);
  std::vector<double> v(img.pixels.begin(), img.pixels.end());
  expect_symmetric(v, 63, 2e-5);
}

TEST(Blur, PreservesSumAndSpreads) {
  DiskRenderOptions o;
  o.width = o.height = 81;
  o.center_px = {40.0, 40.0};
  o.radius_px = 12.0;
  o.dot_grey = 1.0;
  o.background_grey = 0.0;
  const GrayImage sharp = render_disk(o);
  o.blur_sigma_px = 1.5;
  const GrayImage blurred = render_disk(o);
  const double s0 = std::accumulate(sharp.pixels.begin(), sharp.pixels.end(), 0.0);
  const double s1 = std::accumulate(blurred.pixels.begin(), blurred.pixels.end(), 0.0);
  EXPECT_NEAR(s1, s0, 1e-4 * s0);  // normalised kernel, far from the border; float sums
  EXPECT_EQ(sharp.at(40, 40 + 14), 0.0f);
  EXPECT_GT(blurred.at(40, 40 + 14), 0.01f);  // 1.5 sigma outside the edge: ~0.06
  EXPECT_LT(blurred.at(40, 40 + 10), 1.0f - 1e-4f);
  std::vector<double> v(blurred.pixels.begin(), blurred.pixels.end());
  expect_symmetric(v, 81, 1e-5);
  GrayImage same = sharp;
  gaussian_blur(&same, 0.0);
  EXPECT_EQ(same.pixels, sharp.pixels);
}

// ---------------------------------------------------------------------------------------

TEST(Outline, SagittaBoundedAndVertexCountNearOptimal) {
  CameraIntrinsics cam = pinhole_camera();
  cam.model = CameraModel::opencv5;
  cam.params = {1000, 1000, 639.5, 511.5, -0.3, 0.12, 0.001, -0.002, -0.02};
  const auto grid = symmetric_grid(10, 8, 0.04, 0.012);
  const Pose pose = centered_pose(grid, 0.6, Vector3d(0.7, -0.3, 0.4));
  const auto pts = grid_object_points(grid);
  for (double tol : {1e-2, 1e-4, 1e-6}) {
    for (int i : {0, 37, 79}) {
      std::vector<Vector2d> poly;
      std::vector<double> t;
      ASSERT_TRUE(synth_detail::project_circle_outline(cam, pose, pts[i], grid.radius_m, tol, &poly, &t));
      ASSERT_EQ(poly.size(), t.size());
      double worst = 0.0;
      for (std::size_t k = 0; k < poly.size(); ++k) {
        const Vector2d a = poly[k], b = poly[(k + 1) % poly.size()];
        const double ta = t[k], tb = k + 1 < t.size() ? t[k + 1] : t[0] + 2.0 * kPi;
        const Vector2d ab = (b - a).normalized();
        for (int j = 1; j < 8; ++j) {
          const double tj = ta + (tb - ta) * j / 8.0;
          const Vector3d p = pts[i] + grid.radius_m * Vector3d(std::cos(tj), std::sin(tj), 0.0);
          const Vector2d q = *project(cam, transform(pose, p));
          const Vector2d aq = q - a;
          worst = std::max(worst, std::abs(ab.x() * aq.y() - ab.y() * aq.x()));
        }
      }
      // 1.05: the midpoint check underestimates the largest deviation by O(step^2).
      EXPECT_LE(worst, 1.05 * tol) << "tol " << tol << " dot " << i;
      EXPECT_GT(worst, 0.5 * tol) << "tol " << tol << " dot " << i;  // not wastefully fine
    }
  }
  // Fronto-parallel, undistorted: a circle of radius rp px needs pi / acos(1 - tol / rp)
  // chords; the sampler stays within 25% of that.
  const auto pin = pinhole_camera();
  const double rp = 1000.0 * grid.radius_m / 0.8;
  std::vector<Vector2d> poly;
  ASSERT_TRUE(synth_detail::project_circle_outline(pin, centered_pose(grid, 0.8), pts[0], grid.radius_m, 1e-6, &poly));
  const double optimal = kPi / std::acos(1.0 - 1e-6 / rp);
  EXPECT_GE(poly.size(), optimal);
  EXPECT_LE(poly.size(), 1.25 * optimal);
}

TEST(RenderGridView, BoardFillingTheImage) {
  // Close up with distortion: the board extends far beyond the image on every side.
  CameraIntrinsics cam = pinhole_camera(640, 480, 500.0);
  cam.model = CameraModel::opencv5;
  cam.params = {500, 500, 319.5, 239.5, -0.2, 0.05, 0.0, 0.0, 0.0};
  const auto grid = symmetric_grid(10, 8, 0.04, 0.012);
  ViewRenderOptions o;
  o.dot_grey = 1.0;
  o.board_grey = 1.0;
  o.background_grey = 0.0;
  o.depth = SampleDepth::float32;
  const RenderedView v = render_grid_view(cam, centered_pose(grid, 0.15, Vector3d(0.2, 0.1, 0.0)), grid, o);
  ASSERT_FALSE(v.dots.empty());
  for (float x : v.image.pixels) ASSERT_NEAR(x, 1.0, 1e-6);  // float rounding of a sum of 1s
}

TEST(RenderGridView, FrontoParallelCentroidEqualsProjection) {
  const auto cam = pinhole_camera();
  const auto grid = symmetric_grid(10, 8, 0.04, 0.012);
  ViewRenderOptions o;
  const RenderedView v = render_grid_view(cam, centered_pose(grid, 0.8), grid, o);
  ASSERT_EQ(v.dots.size(), 80u);
  ASSERT_EQ(v.image.width, 1280);
  for (const auto& d : v.dots) {
    EXPECT_TRUE(d.in_frame);
    // 1e-9: the outline is a regular polygon around the exact image of the circle.
    EXPECT_LT((d.region_centroid_px - d.projected_center_px).norm(), 1e-9);
  }
  // Greys: dot centre, board between dots, background outside the board.
  const Vector2d c0 = v.dots[0].projected_center_px;
  EXPECT_EQ(v.image.at(int(std::lround(c0.x())), int(std::lround(c0.y()))), 40.0f);
  const Vector2d mid = 0.5 * (v.dots[0].projected_center_px + v.dots[1].projected_center_px);
  EXPECT_EQ(v.image.at(int(std::lround(mid.x())), int(std::lround(mid.y()))), 210.0f);
  EXPECT_EQ(v.image.at(5, 5), 90.0f);
}

TEST(RenderGridView, FrontoParallelMatchesAnalyticDisks) {
  // Fronto-parallel through a pinhole, every dot images to an exact circle of radius
  // f R / Z: the rendered pixels must equal the analytic disk coverage, also for the dots cut
  // by the image border (the grid is shifted half out of the left and top edges).
  const auto cam = pinhole_camera(320, 240, 800.0);
  const auto grid = symmetric_grid(6, 5, 0.03, 0.011);
  Pose pose = centered_pose(grid, 0.5);
  pose.translation_m += Vector3d(-0.09, -0.07, 0.0);
  ViewRenderOptions o;
  o.dot_grey = 0.0;
  o.board_grey = 1.0;
  o.background_grey = 1.0;
  o.depth = SampleDepth::float32;
  const RenderedView v = render_grid_view(cam, pose, grid, o);
  ASSERT_EQ(v.dots.size(), 30u);
  const double rp = 800.0 * grid.radius_m / 0.5;
  std::vector<double> expect(static_cast<std::size_t>(cam.width) * cam.height, 1.0);
  int cut = 0;
  for (const auto& d : v.dots) {
    cut += !d.in_frame;
    const auto cov = synth_detail::disk_coverage_image(cam.width, cam.height, d.projected_center_px, rp);
    for (std::size_t i = 0; i < cov.size(); ++i) expect[i] -= cov[i];
  }
  EXPECT_GT(cut, 3);
  double worst = 0.0;
  for (std::size_t i = 0; i < expect.size(); ++i) worst = std::max(worst, std::abs(v.image.pixels[i] - expect[i]));
  // Polygon error below 4 sagittas per pixel (see coverage_test) plus float rounding.
  EXPECT_LT(worst, 4.0 * o.max_sagitta_px + 6e-8);
}

TEST(RenderGridView, TiltedViewHasPerspectiveBias) {
  const auto cam = pinhole_camera();
  const auto grid = symmetric_grid(3, 3, 0.04, 0.012);
  // 50 degrees about the x axis, centre at 0.4 m: dots of ~30 px radius.
  const double tilt = 50.0 * kPi / 180.0;
  const RenderedView v = render_grid_view(cam, centered_pose(grid, 0.4, Vector3d(tilt, 0, 0)), grid, {});
  ASSERT_EQ(v.dots.size(), 9u);
  for (const auto& d : v.dots) {
    const double bias = (d.region_centroid_px - d.projected_center_px).norm();
    EXPECT_GT(bias, 0.01);  // the known perspective bias of ellipse centres (~0.3 px here)
    EXPECT_LT(bias, 3.0);
  }
}

// Sum of (1 - value) over a float32 view rendered dot=0 board=background=1, with the bound on
// its float rounding: half an ulp of a value below 1 (6e-8) per fractional pixel.
double dark_sum(const GrayImage& img, double* tol) {
  double sum = 0.0;
  std::size_t fractional = 0;
  for (float v : img.pixels) {
    sum += 1.0 - v;
    fractional += v > 0.0f && v < 1.0f;
  }
  *tol = 6e-8 * fractional + 1e-9;
  return sum;
}

void check_dot_area(const CameraIntrinsics& cam, const Pose& pose, const GridSpec& grid) {
  ViewRenderOptions o;
  o.dot_grey = 0.0;
  o.board_grey = 1.0;
  o.background_grey = 1.0;
  o.depth = SampleDepth::float32;
  const RenderedView v = render_grid_view(cam, pose, grid, o);
  ASSERT_EQ(v.dots.size(), static_cast<std::size_t>(grid.num_points()));
  const auto pts = grid_object_points(grid);
  double area = 0.0;
  std::vector<Vector2d> poly;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    ASSERT_TRUE(v.dots[i].in_frame);
    ASSERT_TRUE(synth_detail::project_circle_outline(cam, pose, pts[i], grid.radius_m, o.max_sagitta_px, &poly));
    area += std::abs(coverage::polygon_signed_area(poly));
  }
  double tol = 0.0;
  const double sum = dark_sum(v.image, &tol);
  EXPECT_NEAR(sum, area, tol);
}

TEST(RenderGridView, DotCoverageEqualsPolygonAreas) {
  const auto grid = symmetric_grid(10, 8, 0.04, 0.012);
  check_dot_area(pinhole_camera(), centered_pose(grid, 0.8, Vector3d(0.3, -0.4, 0.2)), grid);
  CameraIntrinsics dist = pinhole_camera();
  dist.model = CameraModel::opencv5;
  dist.params = {1000, 1000, 639.5, 511.5, -0.3, 0.12, 0.001, -0.002, -0.02};
  check_dot_area(dist, centered_pose(grid, 0.8, Vector3d(0.3, -0.4, 0.2)), grid);
  CameraIntrinsics fish = pinhole_camera();
  fish.model = CameraModel::fisheye4;
  fish.params = {600, 600, 639.5, 511.5, 0.05, -0.01, 0.002, 0.0};
  GridSpec hex = grid;
  hex.kind = GridKind::hexagonal;
  check_dot_area(fish, centered_pose(hex, 0.6, Vector3d(-0.5, 0.2, 1.0)), hex);
}

TEST(RenderGridView, BoardCoverageEqualsBoardPolygonArea) {
  const auto cam = pinhole_camera();
  const auto grid = symmetric_grid(10, 8, 0.04, 0.012);
  const Pose pose = centered_pose(grid, 0.9, Vector3d(0.4, 0.3, 0.1));
  ViewRenderOptions o;
  o.dot_grey = 1.0;
  o.board_grey = 1.0;
  o.background_grey = 0.0;
  o.depth = SampleDepth::float32;
  const RenderedView v = render_grid_view(cam, pose, grid, o);
  ASSERT_FALSE(v.dots.empty());
  std::vector<Vector2d> board;
  // Board = dot bounding box + 1.5 spacings.
  ASSERT_TRUE(synth_detail::project_rectangle_outline(cam, pose, -0.06, 0.42, -0.06, 0.34, o.max_sagitta_px, &board));
  ASSERT_GT(synth_detail::min_inside_distance(board, cam.width, cam.height), 0.0);
  double sum = 0.0;
  std::size_t fractional = 0;
  for (float x : v.image.pixels) {
    sum += x;
    fractional += x > 0.0f && x < 1.0f;
  }
  EXPECT_NEAR(sum, std::abs(coverage::polygon_signed_area(board)), 6e-8 * fractional + 1e-9);
}

TEST(RenderGridView, DistortionBendsCentroids) {
  CameraIntrinsics cam = pinhole_camera();
  cam.model = CameraModel::opencv5;
  cam.params = {1000, 1000, 639.5, 511.5, -0.3, 0.12, 0.0, 0.0, 0.0};
  const auto grid = symmetric_grid(10, 8, 0.04, 0.012);
  const RenderedView v = render_grid_view(cam, centered_pose(grid, 0.7), grid, {});
  ASSERT_EQ(v.dots.size(), 80u);
  // Fronto-parallel but distorted: the corner dots are squeezed radially, so their region
  // centroids move off the projected centres (by far more than the polygon error).
  EXPECT_GT((v.dots[0].region_centroid_px - v.dots[0].projected_center_px).norm(), 1e-3);
}

TEST(RenderGridView, PartlyOutsideAndBehindCamera) {
  const auto cam = pinhole_camera();
  const auto grid = symmetric_grid(10, 8, 0.04, 0.012);
  Pose pose = centered_pose(grid, 0.8);
  pose.translation_m.x() -= 414.5 * 0.8 / 1000.0;  // column 0 (at x = 414.5 px) moved to x = 0
  const RenderedView v = render_grid_view(cam, pose, grid, {});
  ASSERT_EQ(v.dots.size(), 80u);
  int out = 0;
  for (const auto& d : v.dots) out += !d.in_frame;
  EXPECT_GT(out, 0);
  EXPECT_LT(out, 80);
  EXPECT_FALSE(v.dots[0].in_frame);
  EXPECT_TRUE(v.dots[9].in_frame);

  Pose behind = centered_pose(grid, -0.8);
  const RenderedView b = render_grid_view(cam, behind, grid, {});
  EXPECT_TRUE(b.dots.empty());
  EXPECT_TRUE(b.image.empty());
  // Board through the camera plane: rotated 90 degrees about y at 0.1 m.
  const RenderedView s = render_grid_view(cam, centered_pose(grid, 0.1, Vector3d(0, kPi / 2, 0)), grid, {});
  EXPECT_TRUE(s.dots.empty());
}

// ---------------------------------------------------------------------------------------

void check_poses(const CameraIntrinsics& cam, const GridSpec& grid, const PoseSamplingOptions& o) {
  const auto poses = sample_board_poses(cam, grid, o);
  ASSERT_EQ(poses.size(), static_cast<std::size_t>(o.count));
  const auto pts = grid_object_points(grid);
  std::vector<Vector2d> poly;
  for (const auto& pose : poses) {
    const Eigen::Matrix3d R = rotation_matrix(pose.rotation_rad);
    const double tilt = std::acos(std::clamp(R(2, 2), -1.0, 1.0)) * 180.0 / kPi;
    EXPECT_LE(tilt, o.max_tilt_deg + 1e-9);
    double inside = 1e300, minx = 1e300, maxx = -1e300, miny = 1e300, maxy = -1e300;
    for (const auto& p : pts) {
      ASSERT_TRUE(synth_detail::project_circle_outline(cam, pose, p, grid.radius_m, 1e-6, &poly));
      inside = std::min(inside, synth_detail::min_inside_distance(poly, cam.width, cam.height));
      for (const auto& q : poly) {
        minx = std::min(minx, q.x());
        maxx = std::max(maxx, q.x());
        miny = std::min(miny, q.y());
        maxy = std::max(maxy, q.y());
      }
    }
    // The sampler checks with 0.01 px outlines and keeps that much extra margin.
    EXPECT_GE(inside, o.border_margin_px);
    const double fill = std::max((maxx - minx) / cam.width, (maxy - miny) / cam.height);
    EXPECT_GE(fill, o.min_fill - 1e-4);  // 0.02 px of outline error over >= 1000 px
    EXPECT_LE(fill, o.max_fill + 1e-4);
    const RenderedView v = render_grid_view(cam, pose, grid, {});
    ASSERT_EQ(v.dots.size(), pts.size());
    for (const auto& d : v.dots) EXPECT_TRUE(d.in_frame);
  }
}

TEST(SampleBoardPoses, KeepGridInFrameAndTiltBounded) {
  const auto grid = symmetric_grid(10, 8, 0.04, 0.012);
  PoseSamplingOptions o;
  o.count = 8;
  check_poses(pinhole_camera(), grid, o);
  CameraIntrinsics dist = pinhole_camera();
  dist.model = CameraModel::opencv5;
  dist.params = {1000, 1000, 639.5, 511.5, -0.25, 0.08, 0.001, -0.001, 0.0};
  o.max_tilt_deg = 30.0;
  o.min_fill = 0.4;
  o.max_fill = 0.9;
  o.seed = 5;
  GridSpec asym = grid;
  asym.kind = GridKind::asymmetric;
  asym.cols = 4;
  asym.rows = 11;
  check_poses(dist, asym, o);
}

TEST(SampleBoardPoses, Reproducible) {
  const auto cam = pinhole_camera();
  const auto grid = symmetric_grid(10, 8, 0.04, 0.012);
  PoseSamplingOptions o;
  o.count = 4;
  const auto a = sample_board_poses(cam, grid, o);
  const auto b = sample_board_poses(cam, grid, o);
  o.seed = 2;
  const auto c = sample_board_poses(cam, grid, o);
  ASSERT_EQ(a.size(), 4u);
  ASSERT_EQ(c.size(), 4u);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].rotation_rad, b[i].rotation_rad);
    EXPECT_EQ(a[i].translation_m, b[i].translation_m);
    EXPECT_GT((a[i].translation_m - c[i].translation_m).norm(), 1e-6);
  }
  // Impossible request (a fill beyond the image minus its margins): fewer poses, no hang.
  o.min_fill = 0.999;
  o.max_fill = 1.0;
  o.count = 2;
  EXPECT_LT(sample_board_poses(cam, grid, o).size(), 2u);
}

}  // namespace

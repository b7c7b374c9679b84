// unproject() and projection_difference(): round trips for every lens model, and
// differences whose values follow from the geometry by hand.
#include <circlecal/camera.hpp>
#include <circlecal/projection_diff.hpp>

#include <gtest/gtest.h>

#include "covariance_check.hpp"

#include <cmath>

using circlecal::CameraIntrinsics;
using circlecal::CameraModel;

namespace {

CameraIntrinsics camera(CameraModel model, std::vector<double> params, int w = 1280, int h = 960) {
  CameraIntrinsics c;
  c.model = model;
  c.width = w;
  c.height = h;
  c.params = std::move(params);
  return c;
}

std::vector<CameraIntrinsics> every_model() {
  return {
      camera(CameraModel::pinhole, {1000, 1010, 640.3, 479.2}),
      camera(CameraModel::opencv4, {1000, 1010, 640.3, 479.2, -0.25, 0.08, 0.0005, -0.0003}),
      camera(CameraModel::opencv5, {1000, 1010, 640.3, 479.2, -0.25, 0.08, 0.0005, -0.0003, -0.01}),
      camera(CameraModel::opencv8,
             {1000, 1010, 640.3, 479.2, 0.3, -0.05, 0.0004, -0.0002, 0.01, 0.55, -0.03, 0.02}),
      camera(CameraModel::fisheye4, {600, 605, 640.3, 479.2, 0.05, -0.01, 0.002, -0.0005}),
  };
}

// The whole image as the observed region: its four corners.
std::vector<Eigen::Vector2d> frame(int w, int h) { return {{0, 0}, {double(w), 0}, {double(w), double(h)}, {0, double(h)}}; }

}  // namespace

TEST(Unproject, RoundTripsEveryModelOverTheImage) {
  for (const CameraIntrinsics& c : every_model()) {
    int checked = 0;
    for (double v = 0; v <= c.height; v += 40) {
      for (double u = 0; u <= c.width; u += 40) {
        const Eigen::Vector2d q(u, v);
        const auto ray = circlecal::unproject(c, q);
        ASSERT_TRUE(ray.has_value()) << to_string(c.model) << " at " << u << "," << v;
        EXPECT_NEAR(ray->norm(), 1.0, 1e-15);
        const auto back = circlecal::project(c, *ray);
        ASSERT_TRUE(back.has_value());
        EXPECT_LT((*back - q).norm(), 1e-9) << to_string(c.model) << " at " << u << "," << v;
        ++checked;
      }
    }
    EXPECT_EQ(checked, 33 * 25);
  }
}

TEST(Unproject, KnownRayOfThePinholeAndTheFisheye) {
  // Pinhole: pixel (cx + fx, cy) sees the direction (1, 0, 1).
  const CameraIntrinsics p = camera(CameraModel::pinhole, {800, 800, 320, 240});
  const auto r = circlecal::unproject(p, {1120, 240});
  ASSERT_TRUE(r.has_value());
  EXPECT_NEAR(r->x(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(r->z(), std::sqrt(0.5), 1e-12);
  // Equidistant fisheye without distortion: the pixel fx * theta from the centre is at
  // angle theta from the axis.
  const CameraIntrinsics f = camera(CameraModel::fisheye4, {500, 500, 640, 480, 0, 0, 0, 0});
  const double theta = 1.2;
  const auto rf = circlecal::unproject(f, {640, 480 + 500 * theta});
  ASSERT_TRUE(rf.has_value());
  EXPECT_NEAR(std::acos(rf->z()), theta, 1e-12);
  EXPECT_NEAR(rf->x(), 0.0, 1e-12);
}

TEST(Unproject, RefusesPixelsBeyondTheFoldOfTheDistortion) {
  // k1 = -0.5: x_d = x (1 - 0.5 x^2) peaks at x = sqrt(2/3), x_d = 0.544; a pixel further
  // out than fx * 0.544 has no preimage.
  const CameraIntrinsics c = camera(CameraModel::opencv4, {1000, 1000, 640, 480, -0.5, 0, 0, 0}, 2000, 960);
  EXPECT_TRUE(circlecal::unproject(c, {640 + 500, 480}).has_value());
  EXPECT_FALSE(circlecal::unproject(c, {640 + 600, 480}).has_value());
}

TEST(ConvexHull, DropsInteriorAndCollinearPoints) {
  const auto hull = circlecal::convex_hull({{0, 0}, {2, 0}, {1, 0}, {2, 2}, {0, 2}, {1, 1}, {0.5, 1.5}, {0, 1}});
  ASSERT_EQ(hull.size(), 4u);
  EXPECT_TRUE(circlecal::convex_hull({{0, 0}, {1, 1}, {2, 2}}).size() < 3);
}

TEST(ProjectionDifference, ACameraWithItselfIsZero) {
  for (const CameraIntrinsics& c : every_model()) {
    for (bool fit : {true, false}) {
      circlecal::ProjectionDiffOptions o;
      o.fit_rotation = fit;
      const auto d = circlecal::projection_difference(c, c, frame(c.width, c.height), o);
      EXPECT_EQ(d.count, 81 * 61) << to_string(c.model);  // 0, 16, ..., 1280 by 0, ..., 960
      EXPECT_LT(d.max_px, 1e-8) << to_string(c.model);
    }
  }
}

TEST(ProjectionDifference, OnlyTheObservedRegionIsSampled) {
  const CameraIntrinsics c = every_model()[2];
  // A triangle with the corners (0,0), (320,0), (0,320): samples at multiples of 16 with
  // i + j <= 20, i.e. 21 * 22 / 2 of them.
  const auto d = circlecal::projection_difference(c, c, {{0, 0}, {320, 0}, {0, 320}, {50, 50}});
  EXPECT_EQ(d.count, 21 * 22 / 2);
  EXPECT_EQ(circlecal::projection_difference(c, c, {{0, 0}, {100, 100}}).count, 0) << "a line is no region";
}

TEST(ProjectionDifference, ShiftedPrincipalPointIsOnePixelUnlessARotationAbsorbsIt) {
  for (const CameraIntrinsics& a : every_model()) {
    CameraIntrinsics b = a;
    b.params[2] += 1.0;
    circlecal::ProjectionDiffOptions fixed;
    fixed.fit_rotation = false;
    // The same ray lands exactly 1 px further right in b, whatever the distortion.
    const auto d0 = circlecal::projection_difference(a, b, frame(a.width, a.height), fixed);
    EXPECT_NEAR(d0.rms_px, 1.0, 1e-8) << to_string(a.model);
    EXPECT_NEAR(d0.max_px, 1.0, 1e-8) << to_string(a.model);
    const auto d1 = circlecal::projection_difference(a, b, frame(a.width, a.height));
    // A rotation by ~1/fx about y moves a ray at angle theta from the axis by sec^2(theta)
    // px, not 1: what is left is the spread of tan^2(theta) over this wide field.
    EXPECT_LT(d1.rms_px, 0.25) << to_string(a.model);
    EXPECT_GT(d1.rms_px, 0.0) << to_string(a.model);
  }
  // A narrow field (fx = 8000 over 1280 px: tan^2(theta) < 0.0065) absorbs it almost fully.
  const CameraIntrinsics a = camera(CameraModel::pinhole, {8000, 8000, 640, 480});
  CameraIntrinsics b = a;
  b.params[2] += 1.0;
  const auto d = circlecal::projection_difference(a, b, frame(a.width, a.height));
  EXPECT_LT(d.rms_px, 0.005);
  EXPECT_LT(d.max_px, 0.0065);
  // b sees at pixel q the ray a sees 1 px to its right: R turns the optical axis by
  // ~1/fx towards -x.
  EXPECT_NEAR(d.b_from_a(0, 2), -std::sin(std::atan(1.0 / 8000)), 2e-6);
}

TEST(ProjectionDifference, FocalLengthChangeOfAThousandth) {
  // b = a with fx 0.1% larger. A ray that a images at u is imaged by b at
  // cx + 1.001 (u - cx) for every model here (fx multiplies after the distortion), so the
  // difference at sample (u, v) is 0.001 |u - cx|. With cx, cy at the centre of a region
  // symmetric about them, the best rotation is the identity, and both figures are equal.
  double sum2 = 0.0, max = 0.0;
  int n = 0;
  for (int j = 0; j <= 60; ++j)
    for (int i = 0; i <= 80; ++i) {
      const double e = 0.001 * std::abs(16.0 * i - 640.0);
      sum2 += e * e;
      max = std::max(max, e);
      ++n;
    }
  const double rms = std::sqrt(sum2 / n);
  ASSERT_NEAR(max, 0.64, 1e-12);
  const CameraIntrinsics pin = camera(CameraModel::pinhole, {1000, 1000, 640, 480});
  const CameraIntrinsics radial = camera(CameraModel::opencv5, {1000, 1000, 640, 480, -0.2, 0.05, 0, 0, -0.01});
  const CameraIntrinsics tangential =
      camera(CameraModel::opencv5, {1000, 1000, 640, 480, -0.2, 0.05, 0.0005, -0.0003, -0.01});
  for (const CameraIntrinsics& a : {pin, radial, tangential}) {
    CameraIntrinsics b = a;
    b.params[0] *= 1.001;
    circlecal::ProjectionDiffOptions fixed;
    fixed.fit_rotation = false;
    const auto d0 = circlecal::projection_difference(a, b, frame(1280, 960), fixed);
    EXPECT_EQ(d0.count, n);
    EXPECT_NEAR(d0.rms_px, rms, 1e-8);
    EXPECT_NEAR(d0.max_px, max, 1e-8);
    if (a.params[6] == 0.0) {  // radially symmetric: the fitted rotation is the identity
      const auto d1 = circlecal::projection_difference(a, b, frame(1280, 960));
      EXPECT_NEAR(d1.rms_px, rms, 1e-8);
      EXPECT_LT((d1.b_from_a - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    }
  }
}

namespace circlecal {
namespace {

TEST(ProjectionUncertainty, PropagatesTheIntrinsicsCovariance) {
  CalibrationResult cal;
  cal.intrinsics = CameraIntrinsics{CameraModel::pinhole, 640, 480, {500.0, 500.0, 320.0, 240.0}};
  cal.cam_from_board = {Pose{{0.1, -0.2, 0.05}, {0.0, 0.0, 1.0}}};
  cal.view_used = {true};
  const int total = 4 + 6;
  const std::vector<Eigen::Vector2d> region = {{100, 100}, {500, 100}, {500, 400}, {100, 400}};
  const std::vector<Eigen::Vector2d> samples = region_samples(region, 16.0);
  // Principal point with sigma 0.3 px in x and y (poses certain): every pixel moves by
  // that in x and in y, rms-stdev sqrt((0.09 + 0.09) / 2) = 0.3.
  std::vector<double> cov(total * total, 0.0);
  cov[2 * total + 2] = cov[3 * total + 3] = 0.09;
  cal.compact_covariance = test::dense_as_compact(cov, total);
  ProjectionUncertainty u = projection_uncertainty(cal, samples);
  ASSERT_GT(u.count, 100);
  EXPECT_NEAR(u.rms_px, 0.3, 1e-6);
  EXPECT_NEAR(u.max_px, 0.3, 1e-6);
  // fx with sigma 2 px: u - cx = fx * x moves by x * 2, i.e. |u - cx| / fx * 2, in x only.
  std::fill(cov.begin(), cov.end(), 0.0);
  cov[0] = 4.0;
  cal.compact_covariance = test::dense_as_compact(cov, total);
  u = projection_uncertainty(cal, samples);
  double sum2 = 0.0;
  int n = 0;
  for (const Eigen::Vector2d& q : samples) {
    const double s = std::abs(q.x() - 320.0) / 500.0 * 2.0 / std::sqrt(2.0);
    sum2 += s * s;
    ++n;
  }
  EXPECT_EQ(u.count, n);
  EXPECT_NEAR(u.rms_px, std::sqrt(sum2 / n), 1e-6);
  EXPECT_NEAR(u.max_px, 208.0 / 500.0 * 2.0 / std::sqrt(2.0), 1e-6);  // the farthest column, x = 112 = 7 * 16
  // One board, its rotation uncertain by 1 mrad about y, everything else exact: at
  // infinity the ray turns with the (only) frame, by 1 mrad, so q moves by fx * 1e-3 / cos^2
  // at the centre: 0.5 px (the angle-axis derivative turns the axis by ~1e-3 rad only).
  std::fill(cov.begin(), cov.end(), 0.0);
  cov[5 * total + 5] = 1e-6;
  cal.compact_covariance = test::dense_as_compact(cov, total);
  const auto var = projection_covariance(cal, Eigen::Vector2d(320.0, 240.0));
  ASSERT_TRUE(var);
  EXPECT_NEAR(std::sqrt(var->trace()), 0.5, 0.005);
  // A covariance of the wrong size gives nothing.
  cal.compact_covariance = test::dense_as_compact(std::vector<double>(9, 0.0), 3);
  EXPECT_EQ(projection_uncertainty(cal, samples).count, 0);
}

}  // namespace
}  // namespace circlecal

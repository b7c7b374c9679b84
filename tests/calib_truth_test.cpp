// Calibration against ground truth: are the reported sigmas honest (truth within 3 sigma
// as often as a Gaussian says), and does the whole chain render -> detect -> calibrate land
// on the true camera?
#include <circlecal/calibrate.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/synth.hpp>

#include <gtest/gtest.h>

#include "test_util.hpp"

#include <cmath>
#include <cstdio>
#include <random>

namespace circlecal {
namespace {

GridSpec board() { return {GridKind::symmetric, 10, 8, 0.025, 0.0075}; }  // kind, cols, rows, spacing, radius

CameraIntrinsics camera_opencv5(int width, int height, double f) {
  CameraIntrinsics c;
  c.model = CameraModel::opencv5;
  c.width = width;
  c.height = height;
  // A moderately distorting lens, principal point off the image centre.
  c.params = {f, 0.998 * f, 0.5 * (width - 1) + 6.0, 0.5 * (height - 1) - 4.0, -0.25, 0.08, 0.0005, -0.0003, -0.01};
  return c;
}

// With Gaussian noise and a correct covariance, |est - truth| <= 3 sigma holds for 99.7% of
// the (parameter, seed) pairs; 95% leaves room for the finite-sample sigma and the mild
// non-linearity, but fails for sigmas that are too small by a third or more. The RMS of the
// normalised errors z = (est - truth) / sigma must be near 1 (too large: optimistic sigmas;
// too small: inflated ones, which the 3-sigma rate alone would not catch).
TEST(CalibTruth, SigmasAreConsistentWithTheTruth) {
  constexpr int kSeeds = 30;
  constexpr double kNoisePx = 0.05;
  const GridSpec grid = board();
  const CameraIntrinsics truth = camera_opencv5(960, 720, 864.0);
  const int n = num_params(truth.model);
  int inside = 0, total = 0;
  double sum_z2 = 0.0;
  std::vector<int> inside_per_param(n, 0);
  for (int seed = 1; seed <= kSeeds; ++seed) {
    PoseSamplingOptions po;
    po.count = 8;
    po.seed = 100 + seed;
    po.max_tilt_deg = 50.0;
    const std::vector<Pose> poses = sample_board_poses(truth, grid, po);
    ASSERT_EQ(poses.size(), 8u);
    const auto views = test::project_views(truth, grid, poses, kNoisePx, 1000 + seed);
    ASSERT_EQ(views.size(), 8u);
    CalibrationOptions options;
    options.bias = BiasCorrection::none;  // true projected centres: the plain model
    options.model = truth.model;
    const CalibrationResult r = calibrate(views, grid, truth.width, truth.height, options);
    ASSERT_EQ(r.status, CalibrationStatus::converged) << r.message;
    ASSERT_EQ(r.param_stddev.size(), static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      ASSERT_GT(r.param_stddev[i], 0.0) << "param " << i;
      const double z = (r.intrinsics.params[i] - truth.params[i]) / r.param_stddev[i];
      sum_z2 += z * z;
      ++total;
      if (std::abs(z) <= 3.0) ++inside, ++inside_per_param[i];
    }
  }
  const double rate = static_cast<double>(inside) / total;
  const double rms_z = std::sqrt(sum_z2 / total);
  std::printf("[ sigma consistency ] %d of %d (parameter, seed) pairs within 3 sigma: %.1f%%; RMS z = %.3f\n", inside,
              total, 100.0 * rate, rms_z);
  std::printf("[ sigma consistency ] per parameter (of %d):", kSeeds);
  for (int i = 0; i < n; ++i) std::printf(" %d", inside_per_param[i]);
  std::printf("\n");
  EXPECT_GE(rate, 0.95);
  EXPECT_GT(rms_z, 0.7);
  EXPECT_LT(rms_z, 1.4);
}

// Render -> detect (default locator) -> calibrate, against the renderer's camera.
TEST(CalibTruth, RenderedImagesCalibrateToTheTruth) {
  const GridSpec grid = board();
  const CameraIntrinsics truth = camera_opencv5(640, 480, 576.0);
  PoseSamplingOptions po;
  po.count = 8;
  po.seed = 21;
  po.max_tilt_deg = 40.0;
  po.min_fill = 0.4;
  po.max_fill = 0.8;
  const std::vector<Pose> poses = sample_board_poses(truth, grid, po);
  ASSERT_EQ(poses.size(), 8u);
  ViewRenderOptions ro;
  ro.noise.snr_db = 40.0;
  ro.depth = SampleDepth::u8;
  ro.blur_sigma_px = 0.5;
  GridDetectOptions detect;
  std::vector<ViewObservation> views;
  double sum_sq_err = 0.0;
  int points = 0;
  for (size_t v = 0; v < poses.size(); ++v) {
    ro.noise.seed = 50 + v;
    const RenderedView rendered = render_grid_view(truth, poses[v], grid, ro);
    ASSERT_EQ(rendered.dots.size(), static_cast<size_t>(grid.num_points()));
    const GridObservation obs = detect_grid(rendered.image, grid, detect);
    ASSERT_TRUE(obs.found()) << "view " << v << ": " << obs.message;
    // The order is fixed up to the board's 180-degree symmetry (docs/conventions.md), which
    // calibration does not mind (the pose turns with it): compare with the truth both ways.
    double direct = 0.0, flipped = 0.0;
    const int np = grid.num_points();
    for (int i = 0; i < np; ++i) {
      direct += (obs.points_px[i] - rendered.dots[i].projected_center_px).squaredNorm();
      flipped += (obs.points_px[np - 1 - i] - rendered.dots[i].projected_center_px).squaredNorm();
    }
    sum_sq_err += std::min(direct, flipped);
    points += np;
    views.push_back({obs.points_px});
  }
  const double detect_rms = std::sqrt(sum_sq_err / points);
  CalibrationOptions options;
  options.model = truth.model;
  const CalibrationResult r = calibrate(views, grid, truth.width, truth.height, options);
  ASSERT_EQ(r.status, CalibrationStatus::converged) << r.message;
  std::printf("[ end to end ] centre error vs projected truth %.4f px RMS; calibration RMS %.4f px\n", detect_rms,
              r.rms_reprojection_error_px);
  const char* names[] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
  for (int i = 0; i < num_params(truth.model); ++i)
    std::printf("[ end to end ] %s est %.5f truth %.5f sigma %.5f (%+.2f sigma)\n", names[i], r.intrinsics.params[i],
                truth.params[i], r.param_stddev[i], (r.intrinsics.params[i] - truth.params[i]) / r.param_stddev[i]);
  // Tolerance. The located centres are the centres of the dots' images, which differ from
  // the projected 3-D centres by the perspective bias (up to ~0.05 px here, 7.5 mm dots at
  // 40 degrees tilt); that error is systematic, so the covariance (noise only) does not cover it.
  // A uniform pixel error e of this kind moves the focal length by about e / (half image
  // width) relatively, i.e. 0.05 / 320 = 0.016%, and the principal point by about e. We
  // therefore allow 4 sigma (noise) plus 0.2% of f for fx, fy and 1 px for cx, cy: wide
  // enough for the bias, and still far tighter than any failed or mis-ordered detection
  // (a flipped view or a centroid locator moves f by percent).
  EXPECT_LT(detect_rms, 0.1);
  EXPECT_LT(r.rms_reprojection_error_px, 0.1);
  for (int i = 0; i < 2; ++i)
    EXPECT_LT(std::abs(r.intrinsics.params[i] - truth.params[i]), 4.0 * r.param_stddev[i] + 0.002 * truth.params[i])
        << names[i];
  for (int i = 2; i < 4; ++i)
    EXPECT_LT(std::abs(r.intrinsics.params[i] - truth.params[i]), 4.0 * r.param_stddev[i] + 1.0) << names[i];
  // k1 changes the edge of the image by k1 r^2 f ~ 0.25 * 0.3 * 576 ~ 40 px: 0.01 in k1 is ~1.5 px there.
  EXPECT_LT(std::abs(r.intrinsics.params[4] - truth.params[4]), 4.0 * r.param_stddev[4] + 0.01) << "k1";
}

}  // namespace
}  // namespace circlecal

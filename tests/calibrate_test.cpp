#include <circlecal/calibrate.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/synth.hpp>

#include "calib/reprojection_cost.hpp"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "test_util.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <random>

namespace circlecal {
namespace {

constexpr double kNoisePx = 0.05;
constexpr int kWidth = 1280, kHeight = 960;

GridSpec test_grid() { return {GridKind::symmetric, 10, 8, 0.03, 0.008}; }  // kind, cols, rows, spacing, radius

CameraIntrinsics test_camera(CameraModel model) {
  CameraIntrinsics c;
  c.model = model;
  c.width = kWidth;
  c.height = kHeight;
  switch (model) {
    case CameraModel::pinhole: c.params = {910.0, 905.0, 645.0, 478.0}; break;
    case CameraModel::opencv4: c.params = {910.0, 905.0, 645.0, 478.0, -0.2, 0.08, 0.001, -0.0005}; break;
    case CameraModel::opencv5: c.params = {910.0, 905.0, 645.0, 478.0, -0.2, 0.08, 0.001, -0.0005, -0.01}; break;
    case CameraModel::opencv8:
      c.params = {910.0, 905.0, 645.0, 478.0, -0.2, 0.08, 0.001, -0.0005, -0.01, 0.01, 0.002, 0.001};
      break;
    case CameraModel::fisheye4: c.params = {520.0, 518.0, 641.0, 482.0, 0.03, -0.01, 0.004, -0.001}; break;
  }
  return c;
}

std::vector<ViewObservation> synth_views(const CameraIntrinsics& camera, const GridSpec& grid, int count,
                                         double noise_px, std::uint64_t seed, std::vector<Pose>* poses_out = nullptr) {
  PoseSamplingOptions po;
  po.count = count;
  po.seed = seed;
  const std::vector<Pose> poses = sample_board_poses(camera, grid, po);
  const std::vector<ViewObservation> views = test::project_views(camera, grid, poses, noise_px, seed);
  EXPECT_EQ(views.size(), poses.size());
  if (poses_out) *poses_out = poses;
  return views;
}

// sqrt(E|r|^2) for N points with p free parameters and per-coordinate noise sigma.
double expected_rms(double sigma, int points, int params) {
  return sigma * std::sqrt(2.0 * (2.0 * points - params) / (2.0 * points));
}

void check_recovery(CameraModel model) {
  SCOPED_TRACE(to_string(model));
  const GridSpec grid = test_grid();
  const CameraIntrinsics truth = test_camera(model);
  const auto views = synth_views(truth, grid, 12, kNoisePx, 7);
  ASSERT_EQ(views.size(), 12u);
  CalibrationOptions options;
  options.bias = BiasCorrection::none;  // projected centres: the plain model
  options.model = model;
  const CalibrationResult r = calibrate(views, grid, kWidth, kHeight, options);
  ASSERT_EQ(r.status, CalibrationStatus::converged) << r.message;
  ASSERT_EQ(r.param_stddev.size(), truth.params.size()) << r.message;
  for (int i = 0; i < 4; ++i) {
    EXPECT_GT(r.param_stddev[i], 0.0);
    EXPECT_LT(std::abs(r.intrinsics.params[i] - truth.params[i]), 4.0 * r.param_stddev[i])
        << "param " << i << " est " << r.intrinsics.params[i] << " sigma " << r.param_stddev[i];
  }
  const int n_points = 12 * grid.num_points();
  const double want = expected_rms(kNoisePx, n_points, num_params(model) + 6 * 12);
  EXPECT_NEAR(r.rms_reprojection_error_px, want, 0.2 * want);
  EXPECT_EQ(r.view_rms_px.size(), 12u);
  EXPECT_EQ(r.residuals_px[0].size(), static_cast<size_t>(grid.num_points()));
}

TEST(Calibrate, RecoversOpenCV5) { check_recovery(CameraModel::opencv5); }
TEST(Calibrate, RecoversPinhole) { check_recovery(CameraModel::pinhole); }
TEST(Calibrate, RecoversFisheye4) { check_recovery(CameraModel::fisheye4); }

// Same points, same model: OpenCV's calibrateCamera must land on the same minimum.
void check_against_opencv(CameraModel model, int cv_flags) {
  SCOPED_TRACE(to_string(model));
  const GridSpec grid = test_grid();
  const CameraIntrinsics truth = test_camera(model);
  const auto views = synth_views(truth, grid, 12, kNoisePx, 11);
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  std::vector<cv::Point3f> o;
  for (const auto& p : grid_object_points(grid)) o.emplace_back(p.x(), p.y(), p.z());
  // OpenCV takes float points: both solve the same rounded points.
  std::vector<ViewObservation> rounded;
  for (const auto& v : views) {
    obj.push_back(o);
    std::vector<cv::Point2f> pts;
    ViewObservation rv;
    for (const auto& p : v.points_px) {
      pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
      rv.points_px.emplace_back(pts.back().x, pts.back().y);
    }
    img.push_back(pts);
    rounded.push_back(rv);
  }
  CalibrationOptions options;
  options.bias = BiasCorrection::none;  // projected centres: the plain model
  options.model = model;
  const CalibrationResult r = calibrate(rounded, grid, kWidth, kHeight, options);
  ASSERT_EQ(r.status, CalibrationStatus::converged) << r.message;
  cv::Mat k, dist, std_intrinsics, std_extrinsics, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  const double cv_rms = cv::calibrateCamera(
      obj, img, cv::Size(kWidth, kHeight), k, dist, rvecs, tvecs, std_intrinsics, std_extrinsics, per_view, cv_flags,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, DBL_EPSILON));
  const int n = num_params(model);
  std::vector<double> cv_params = {k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2)};
  for (int i = 4; i < n; ++i) cv_params.push_back(dist.at<double>(i - 4));
  // OpenCV 4.6 estimates the residual variance as |r|^2 / (points - free params), per
  // point; ours is per coordinate, |r|^2 / (2 points - free params).
  const int points = 12 * grid.num_points();
  const int free_params = n + 6 * 12;
  const double to_opencv = std::sqrt((2.0 * points - free_params) / (points - free_params));
  for (int i = 0; i < n; ++i) {
    EXPECT_LT(std::abs(r.intrinsics.params[i] - cv_params[i]), r.param_stddev[i] / 10.0) << "param " << i;
    EXPECT_NEAR(r.param_stddev[i] * to_opencv, std_intrinsics.at<double>(i), 0.02 * std_intrinsics.at<double>(i))
        << "param " << i;
  }
  EXPECT_NEAR(r.rms_reprojection_error_px, cv_rms, 1e-4);
}

TEST(Calibrate, MatchesOpenCVCalibrateCamera) {
  check_against_opencv(CameraModel::opencv5, 0);
  check_against_opencv(CameraModel::opencv4, cv::CALIB_FIX_K3);
  check_against_opencv(CameraModel::opencv8, cv::CALIB_RATIONAL_MODEL);
  check_against_opencv(CameraModel::pinhole,
                       cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST);
}

// cv::fisheye::calibrate is the reference for fisheye4 (no standard deviations there).
TEST(Calibrate, MatchesOpenCVFisheyeCalibrate) {
  const GridSpec grid = test_grid();
  const auto views = synth_views(test_camera(CameraModel::fisheye4), grid, 12, kNoisePx, 13);
  std::vector<std::vector<cv::Point3d>> obj;
  std::vector<std::vector<cv::Point2d>> img;
  std::vector<cv::Point3d> o;
  for (const auto& p : grid_object_points(grid)) o.emplace_back(p.x(), p.y(), p.z());
  for (const auto& v : views) {
    obj.push_back(o);
    std::vector<cv::Point2d> pts;
    for (const auto& p : v.points_px) pts.emplace_back(p.x(), p.y());
    img.push_back(pts);
  }
  CalibrationOptions options;
  options.bias = BiasCorrection::none;  // projected centres: the plain model
  options.model = CameraModel::fisheye4;
  const CalibrationResult r = calibrate(views, grid, kWidth, kHeight, options);
  ASSERT_EQ(r.status, CalibrationStatus::converged) << r.message;
  cv::Matx33d k;
  cv::Vec4d dist;
  std::vector<cv::Vec3d> rvecs, tvecs;
  const double cv_rms = cv::fisheye::calibrate(
      obj, img, cv::Size(kWidth, kHeight), k, dist, rvecs, tvecs,
      cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-14));
  const std::vector<double> cv_params = {k(0, 0), k(1, 1), k(0, 2), k(1, 2), dist[0], dist[1], dist[2], dist[3]};
  for (int i = 0; i < 8; ++i)
    EXPECT_LT(std::abs(r.intrinsics.params[i] - cv_params[i]), r.param_stddev[i] / 10.0) << "param " << i;
  EXPECT_NEAR(r.rms_reprojection_error_px, cv_rms, 1e-4);
}

TEST(Calibrate, TwoViewsAreTooFew) {
  const GridSpec grid = test_grid();
  auto views = synth_views(test_camera(CameraModel::pinhole), grid, 2, kNoisePx, 3);
  const CalibrationResult r = calibrate(views, grid, kWidth, kHeight, CalibrationOptions{});
  EXPECT_EQ(r.status, CalibrationStatus::too_few_views) << r.message;
  EXPECT_NE(r.message.find("at least 3"), std::string::npos) << r.message;
}

TEST(Calibrate, FrontoParallelViewsAreDegenerate) {
  const GridSpec grid = test_grid();
  const CameraIntrinsics camera = test_camera(CameraModel::pinhole);
  Pose pose;
  pose.translation_m = Eigen::Vector3d(-0.13, -0.1, 0.6);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, kNoisePx);
  std::vector<ViewObservation> views(5);
  for (auto& v : views)
    for (const auto& p : grid_object_points(grid)) {
      const double nx = noise(rng);
      const double ny = noise(rng);
      v.points_px.push_back(*project(camera, transform(pose, p)) + Eigen::Vector2d(nx, ny));
    }
  const CalibrationResult r = calibrate(views, grid, kWidth, kHeight, CalibrationOptions{});
  EXPECT_EQ(r.status, CalibrationStatus::degenerate_views) << r.message;
  EXPECT_NE(r.message.find("focal length"), std::string::npos) << r.message;
}

TEST(Calibrate, CollinearPointsAreReported) {
  const GridSpec grid = test_grid();
  std::vector<ViewObservation> views(4);
  for (auto& v : views)
    for (int i = 0; i < grid.num_points(); ++i) v.points_px.emplace_back(100.0 + 5.0 * i, 200.0 + 2.0 * i);
  const CalibrationResult r = calibrate(views, grid, kWidth, kHeight, CalibrationOptions{});
  EXPECT_EQ(r.status, CalibrationStatus::collinear_points) << r.message;
  EXPECT_NE(r.message.find("line"), std::string::npos) << r.message;
}

TEST(Calibrate, NonConvergenceIsAStatus) {
  const GridSpec grid = test_grid();
  const auto views = synth_views(test_camera(CameraModel::opencv5), grid, 12, kNoisePx, 7);
  CalibrationOptions options;
  options.bias = BiasCorrection::none;  // projected centres: the plain model
  options.max_iterations = 1;
  options.compute_covariance = false;
  const CalibrationResult r = calibrate(views, grid, kWidth, kHeight, options);
  EXPECT_EQ(r.status, CalibrationStatus::not_converged) << r.message;
  EXPECT_FALSE(r.converged);
}

TEST(Calibrate, RejectsGrossOutliers) {
  const GridSpec grid = test_grid();
  const CameraIntrinsics truth = test_camera(CameraModel::opencv5);
  auto views = synth_views(truth, grid, 12, kNoisePx, 9);
  views[2].points_px[5] += Eigen::Vector2d(4.0, -3.0);
  views[7].points_px[40] += Eigen::Vector2d(-5.0, 2.0);
  CalibrationOptions options;
  options.bias = BiasCorrection::none;  // projected centres: the plain model
  options.outlier_k_sigma = 5.0;
  options.loss = RobustLoss::huber;
  options.loss_scale_px = 0.2;
  const CalibrationResult r = calibrate(views, grid, kWidth, kHeight, options);
  ASSERT_EQ(r.status, CalibrationStatus::converged) << r.message;
  auto has = [&](int v, int p) {
    for (const auto& o : r.outliers)
      if (o.view == v && o.point == p) return true;
    return false;
  };
  EXPECT_TRUE(has(2, 5));
  EXPECT_TRUE(has(7, 40));
  EXPECT_LE(r.outliers.size(), 6u);
  for (int i = 0; i < 4; ++i)
    EXPECT_LT(std::abs(r.intrinsics.params[i] - truth.params[i]), 4.0 * r.param_stddev[i]) << "param " << i;
}

// A garbage view (its points alternately 20 px left and right) whose every point the outlier
// rounds reject leaves its pose block without a residual: the covariance leaves it out
// (held) instead of aborting in Ceres, and the other views' covariance stands.
TEST(Calibrate, FullyRejectedViewKeepsTheCovariance) {
  CalibrationOptions options;  // compute_covariance: on by default
  options.outlier_k_sigma = 3.0;
  options.bias = BiasCorrection::none;  // projected centres: the plain model
  const CameraIntrinsics truth = test_camera(CameraModel::opencv5);
  const GridSpec grid = test_grid();
  auto views = synth_views(truth, grid, 12, kNoisePx, 9);
  for (size_t i = 0; i < views[4].points_px.size(); ++i)  // no pose explains it: every point 20 px off
    views[4].points_px[i].x() += i % 2 == 0 ? 20.0 : -20.0;
  const CalibrationResult r = calibrate(views, grid, kWidth, kHeight, options);
  ASSERT_EQ(r.status, CalibrationStatus::converged) << r.message;
  int rejected_at_4 = 0;
  for (const PointIndex& o : r.outliers) rejected_at_4 += o.view == 4 ? 1 : 0;
  ASSERT_EQ(rejected_at_4, grid.num_points()) << r.message;  // the case under test: the whole view rejected
  ASSERT_EQ(r.param_stddev.size(), truth.params.size()) << r.message;
  for (int i = 0; i < 4; ++i) {
    EXPECT_GT(r.param_stddev[i], 0.0);
    EXPECT_LT(std::abs(r.intrinsics.params[i] - truth.params[i]), 4.0 * r.param_stddev[i]) << "param " << i;
  }
  EXPECT_EQ(r.message.find("covariance unavailable"), std::string::npos) << r.message;
}

TEST(Calibrate, FixedParametersStay) {
  const GridSpec grid = test_grid();
  const auto views = synth_views(test_camera(CameraModel::opencv5), grid, 12, kNoisePx, 7);
  CalibrationOptions options;
  options.bias = BiasCorrection::none;  // projected centres: the plain model
  options.fix_principal_point = true;
  options.fix_aspect_ratio = true;
  options.fix_k3 = true;
  const CalibrationResult r = calibrate(views, grid, kWidth, kHeight, options);
  ASSERT_EQ(r.status, CalibrationStatus::converged) << r.message;
  EXPECT_DOUBLE_EQ(r.intrinsics.params[2], 0.5 * (kWidth - 1));
  EXPECT_DOUBLE_EQ(r.intrinsics.params[3], 0.5 * (kHeight - 1));
  EXPECT_DOUBLE_EQ(r.intrinsics.params[1], r.intrinsics.params[0]);
  EXPECT_EQ(r.intrinsics.params[8], 0.0);
  EXPECT_EQ(r.param_stddev[2], 0.0);
}

TEST(Calibrate, OptionsValidation) {
  CalibrationOptions o;
  o.bias = BiasCorrection::none;  // projected centres: the plain model
  std::string error;
  EXPECT_TRUE(o.IsValid(&error));
  o.fixed_params = {12};
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.model = CameraModel::pinhole;
  o.fix_k3 = true;
  EXPECT_FALSE(o.IsValid(&error));
}

// The autodiff Jacobian of a functor (the plain one, or the bias model's) against central
// differences, per model.
template <typename Model, typename Cost = calib::ReprojectionCost<Model>>
void check_jacobian(const std::vector<double>& params_in, const Cost& cost) {
  constexpr int kN = Model::kNumParams;
  using Jet = ceres::Jet<double, kN + 6>;
  double x[kN + 6];
  for (int i = 0; i < kN; ++i) x[i] = params_in[i];
  const double pose[6] = {0.3, -0.2, 0.1, -0.1, 0.05, 0.5};
  for (int i = 0; i < 6; ++i) x[kN + i] = pose[i];
  Jet jx[kN + 6], jr[2];
  for (int i = 0; i < kN + 6; ++i) jx[i] = Jet(x[i], i);
  ASSERT_TRUE(cost(jx, jx + kN, jr));
  for (int i = 0; i < kN + 6; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[i]));
    double xp[kN + 6], xm[kN + 6], rp[2], rm[2];
    std::copy(x, x + kN + 6, xp);
    std::copy(x, x + kN + 6, xm);
    xp[i] += h;
    xm[i] -= h;
    ASSERT_TRUE(cost(xp, xp + kN, rp));
    ASSERT_TRUE(cost(xm, xm + kN, rm));
    for (int k = 0; k < 2; ++k) {
      const double numeric = (rp[k] - rm[k]) / (2.0 * h);
      EXPECT_NEAR(jr[k].v[i], numeric, 1e-5 * std::max(1.0, std::abs(numeric))) << "residual " << k << " param " << i;
    }
  }
}

template <typename Model>
void check_both_jacobians(CameraModel model) {
  const Eigen::Vector2d observed(300.0, 200.0);
  const Eigen::Vector3d point(0.09, 0.06, 0.0);
  const std::vector<double> params = test_camera(model).params;
  check_jacobian<Model>(params, calib::ReprojectionCost<Model>(observed, point, 0.0));
  check_jacobian<Model>(params, calib::CircleCentreCost<Model>(observed, point, 0.02, 0.0, kBiasModelSamples));
}

TEST(Calibrate, FunctorJacobianMatchesCentralDifferences) {
  check_both_jacobians<PinholeModel>(CameraModel::pinhole);
  check_both_jacobians<OpenCV4Model>(CameraModel::opencv4);
  check_both_jacobians<OpenCV5Model>(CameraModel::opencv5);
  check_both_jacobians<OpenCV8Model>(CameraModel::opencv8);
  check_both_jacobians<Fisheye4Model>(CameraModel::fisheye4);
}

}  // namespace
}  // namespace circlecal

// Issue 15: on the clean rendered demo set, k-sigma rounds reject points of the small dots
// at the periphery, whose locator noise is several times the big dots' (the rule's RMS is
// that of all points): 5 at k = 4 before this round's locator changes, 6 at k = 3.5 now.
// With outlier_min_px (0.05 px) no clean point is rejected, and a point moved by 1 px is.
namespace circlecal {
namespace {
TEST(CalibrateOutliers, CleanDemoRejectsNothingAndAOnePixelErrorIsRejected) {
  const std::string demo = std::string(CIRCLECAL_SOURCE_DIR) + "/data/demo/";
  const GridSpec grid{GridKind::symmetric, 10, 8, 0.025, 0.0075};
  std::vector<ViewObservation> views;
  int width = 0, height = 0;
  for (int i = 0; i < 12; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "view_%02d.png", i);
    const GrayImage img = read_image(demo + name);
    width = img.width;
    height = img.height;
    const GridObservation obs = detect_grid(img, grid, GridDetectOptions{});
    ASSERT_TRUE(obs.found()) << name << ": " << obs.message;
    views.push_back({obs.points_px});
  }
  CalibrationOptions options;  // the demo config's rounds, and a stricter k
  options.max_outlier_rounds = 5;
  for (const double k : {4.0, 3.5}) {
    options.outlier_k_sigma = k;
    const CalibrationResult clean = calibrate(views, grid, width, height, options);
    ASSERT_TRUE(clean.ok()) << clean.message;
    EXPECT_EQ(clean.outliers.size(), 0u) << "k = " << k;
  }
  // Without the floor, k = 3.5 rejects clean points of the small periphery dots (6 were
  // measured; a Gaussian of one sigma for all would give ~1).
  CalibrationOptions no_floor = options;
  no_floor.outlier_min_px = 0.0;
  EXPECT_GE(calibrate(views, grid, width, height, no_floor).outliers.size(), 3u);
  options.outlier_k_sigma = 4.0;
  views[3].points_px[20] += Eigen::Vector2d(0.8, -0.6);  // 1 px
  const CalibrationResult corrupted = calibrate(views, grid, width, height, options);
  ASSERT_TRUE(corrupted.ok()) << corrupted.message;
  ASSERT_EQ(corrupted.outliers.size(), 1u);
  EXPECT_EQ(corrupted.outliers[0].view, 3);
  EXPECT_EQ(corrupted.outliers[0].point, 20);
}
}  // namespace
}  // namespace circlecal

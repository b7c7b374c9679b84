// The bias model's prediction (circlecal/circle_image.hpp) against independent references:
// a dense projected boundary, the renderer's images located by the default locator, and calibrations
// against the true camera with the model on and off.
#include <circlecal/calibrate.hpp>
#include <circlecal/circle_image.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/projection_diff.hpp>
#include <circlecal/synth.hpp>


#include <gtest/gtest.h>

#include <cstdio>

#include <cmath>
#include <random>

namespace circlecal {
namespace {

CameraIntrinsics strong_opencv5() {
  // A wide lens with strong barrel distortion (k1 = -0.35), 1280 x 960.
  return {CameraModel::opencv5, 1280, 960, {900.0, 902.0, 645.3, 478.9, -0.35, 0.15, 0.0012, -0.0007, -0.03}};
}

CameraIntrinsics fisheye() {
  return {CameraModel::fisheye4, 1280, 960, {520.0, 521.0, 641.0, 482.0, 0.05, -0.02, 0.004, -0.001}};
}

Pose tilted_pose(double tilt_deg, const Eigen::Vector3d& t) {
  Pose p;
  p.rotation_rad = Eigen::Vector3d(0.3, 1.0, 0.1).normalized() * (tilt_deg * M_PI / 180.0);
  p.translation_m = t;
  return p;
}

// Area centroid of the polygon through n projected points of the 3-D boundary: an
// independent reference (no conic, no affine sampling).
Eigen::Vector2d dense_centroid(const CameraIntrinsics& cam, const Pose& pose, const Eigen::Vector2d& c, double r,
                               int n = 20000) {
  std::vector<Eigen::Vector2d> pts;
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * M_PI * k / n;
    const auto uv = project(cam, transform(pose, Eigen::Vector3d(c.x() + r * std::cos(a), c.y() + r * std::sin(a), 0)));
    EXPECT_TRUE(uv.has_value());
    pts.push_back(*uv);
  }
  const Eigen::Vector2d o = pts[0];
  double a2 = 0, sx = 0, sy = 0;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d p = pts[k] - o, q = pts[(k + 1) % n] - o;
    const double cr = p.x() * q.y() - q.x() * p.y();
    a2 += cr;
    sx += (p.x() + q.x()) * cr;
    sy += (p.y() + q.y()) * cr;
  }
  return o + Eigen::Vector2d(sx, sy) / (3.0 * a2);
}

TEST(PredictedCircleCentre, PinholeIsTheExactEllipseCentreForAnySampleCount) {
  CameraIntrinsics cam = strong_opencv5();
  cam.model = CameraModel::pinhole;
  cam.params.resize(4);
  const Pose pose = tilted_pose(60.0, {-0.05, 0.03, 0.35});
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.12, -0.06)}) {
    const Eigen::Vector2d ref = dense_centroid(cam, pose, c, 0.02);
    const Eigen::Vector2d projected = *project(cam, transform(pose, Eigen::Vector3d(c.x(), c.y(), 0.0)));
    EXPECT_GT((ref - projected).norm(), 0.3);  // the perspective bias is large here
    for (int k : {4, 8, 10, 16}) {
      const auto pred = predicted_circle_centre(cam, pose, c, 0.02, k);
      ASSERT_TRUE(pred.has_value());
      // The dense polygon's own error is ~1e-9 px.
      EXPECT_LT((*pred - ref).norm(), 1e-7) << "samples " << k;
    }
  }
}

TEST(PredictedCircleCentre, DistortedMatchesTheDenseBoundary) {
  for (const CameraIntrinsics& cam : {strong_opencv5(), fisheye()}) {
    const Pose pose = tilted_pose(55.0, {-0.1, -0.05, 0.4});
    double worst_default = 0.0, worst6 = 0.0, worst16 = 0.0, worst_bias = 0.0;
    for (double x = -0.2; x <= 0.2; x += 0.1)
      for (double y = -0.15; y <= 0.15; y += 0.075) {
        const Eigen::Vector2d c(x, y);
        const Eigen::Vector2d ref = dense_centroid(cam, pose, c, 0.025);
        const auto p_default = predicted_circle_centre(cam, pose, c, 0.025);
        const auto p6 = predicted_circle_centre(cam, pose, c, 0.025, 6);
        const auto p16 = predicted_circle_centre(cam, pose, c, 0.025, 16);
        ASSERT_TRUE(p_default && p6 && p16);
        worst_default = std::max(worst_default, (*p_default - ref).norm());
        worst6 = std::max(worst6, (*p6 - ref).norm());
        worst16 = std::max(worst16, (*p16 - ref).norm());
        worst_bias = std::max(worst_bias, (ref - *project(cam, transform(pose, {x, y, 0.0}))).norm());
      }
    EXPECT_GT(worst_bias, 0.2) << to_string(cam.model);  // a bias worth modelling
    // Spectral convergence, for dots ~110 px across near the corner of a k1 = -0.35 lens:
    // measured 4e-3 px with 6 samples, 2e-5 with the default 8, 8e-8 with 16.
    EXPECT_GT(worst6, 10.0 * worst_default) << to_string(cam.model);
    EXPECT_LT(worst_default, 1e-4) << to_string(cam.model);
    EXPECT_LT(worst16, 1e-6) << to_string(cam.model);
  }
}

TEST(PredictedCircleCentre, RefusesCirclesReachingBehindTheCamera) {
  const CameraIntrinsics cam = strong_opencv5();
  Pose pose;
  pose.translation_m = {0.0, 0.0, 0.01};
  pose.rotation_rad = {M_PI / 2.0 - 0.05, 0.0, 0.0};  // board nearly edge-on, through z = 0
  EXPECT_FALSE(predicted_circle_centre(cam, pose, {0.0, 0.0}, 0.05).has_value());
  EXPECT_FALSE(predicted_circle_centre(cam, Pose{}, {0.0, 0.0}, 0.05).has_value());  // centre at z = 0
}

// The prediction is what the locator measures: render a tilted view with big dots, locate
// them, and compare. A pinhole camera makes each dot an exact ellipse, whose centre both
// model_fit and model_centroid measure. A lens bends the dot: then model_fit's ellipse
// centre leaves the region's centroid by a second-order amount (measured 0.005-0.028 px
// here with the strong lens), while model_centroid, the default, measures the centroid the
// model predicts (docs/bias_model.md).
double worst_located_minus_predicted(const CameraIntrinsics& cam, double radius_m, double min_bias_px,
                                     const std::string& locator) {
  GridSpec grid{*parse_grid_size("symmetric:4x3", nullptr)};
  grid.spacing_m = 0.05;
  grid.radius_m = radius_m;
  const Pose pose = tilted_pose(60.0, {-0.06, -0.04, 0.30});
  ViewRenderOptions ro;
  ro.depth = SampleDepth::u16;
  ro.blur_sigma_px = 0.5;
  const RenderedView view = render_grid_view(cam, pose, grid, ro);
  EXPECT_FALSE(view.dots.empty());
  if (view.dots.empty()) return 1e9;
  const GridLocators locators = make_grid_locators(locator);
  const GridObservation obs = detect_grid(view.image, grid, GridDetectOptions{}, *locators.locator, locators.fallback.get());
  EXPECT_TRUE(obs.found()) << obs.message;
  if (!obs.found()) return 1e9;
  const auto object = grid_object_points(grid);
  double worst = 0.0, worst_bias = 0.0;
  for (size_t i = 0; i < object.size(); ++i) {
    const auto pred = predicted_circle_centre(cam, pose, object[i].head<2>(), grid.radius_m);
    EXPECT_TRUE(pred.has_value());
    if (!pred) return 1e9;
    worst = std::max(worst, (obs.points_px[i] - *pred).norm());
    worst_bias = std::max(worst_bias, (obs.points_px[i] - view.dots[i].projected_center_px).norm());
  }
  EXPECT_GT(worst_bias, min_bias_px);  // the located centres are far from the projected ones
  return worst;
}

TEST(PredictedCircleCentre, MatchesTheLocatedCentreOfARenderedDot) {
  CameraIntrinsics pinhole = strong_opencv5();
  pinhole.model = CameraModel::pinhole;
  pinhole.params.resize(4);
  // Dots ~40-100 px across at 60 deg, exact ellipses.
  EXPECT_LT(worst_located_minus_predicted(pinhole, 0.016, 0.5, "model_fit"), 0.001);
  EXPECT_LT(worst_located_minus_predicted(pinhole, 0.016, 0.5, "model_centroid"), 0.001);
  // The same through a moderate (k1 = -0.12) and the strong (k1 = -0.35) lens.
  CameraIntrinsics moderate = strong_opencv5();
  moderate.params = {900.0, 902.0, 645.3, 478.9, -0.12, 0.04, 0.0005, -0.0003, 0.0};
  // Measured 2e-5 and 6e-5 px; the bound is 0.005 px.
  EXPECT_LT(worst_located_minus_predicted(moderate, 0.016, 0.5, "model_centroid"), 0.001);
  EXPECT_LT(worst_located_minus_predicted(strong_opencv5(), 0.016, 0.5, "model_centroid"), 0.001);
  EXPECT_GT(worst_located_minus_predicted(strong_opencv5(), 0.016, 0.5, "model_fit"), 0.01);  // why not model_fit
}

// The edge locators under the strong lens: ellipse_moment measures the fitted ellipse's
// centre, edge_centroid the area centroid of the edge points' contour, which is what the
// bias model predicts.
TEST(PredictedCircleCentre, EdgeCentroidMeasuresThePredictionUnderAStrongLens) {
  const double ellipse = worst_located_minus_predicted(strong_opencv5(), 0.016, 0.5, "ellipse_moment");
  const double contour = worst_located_minus_predicted(strong_opencv5(), 0.016, 0.5, "edge_centroid");
  std::printf("[edge_centroid] strong lens, 60 deg: worst |located - predicted| %.4f px (ellipse_moment %.4f px)\n",
              contour, ellipse);
  EXPECT_LT(contour, 0.5 * ellipse);
  EXPECT_LT(contour, 0.02);  // measured 0.0105: edge-point noise, not the bend
}

// Calibration from measured centres, with the bias model on and off, against the floor:
// the same calibration from the true projected centres with the same noise.
struct TruthErrors {
  double floor = 0, none = 0, model = 0;
};

// Projection error against the true camera over the observed region (implied rotation fitted).
double projection_error(const CameraIntrinsics& est, const CameraIntrinsics& truth,
                        const std::vector<ViewObservation>& views) {
  std::vector<Eigen::Vector2d> region;
  for (const auto& v : views) region.insert(region.end(), v.points_px.begin(), v.points_px.end());
  const ProjectionDiffResult d = projection_difference(est, truth, region);
  EXPECT_GT(d.count, 100);
  return d.rms_px;
}

TruthErrors calibrate_three_ways(const CameraIntrinsics& cam, const GridSpec& grid, double max_tilt_deg,
                                 double noise_px, std::uint64_t seed) {
  PoseSamplingOptions po;
  po.count = 14;
  po.max_tilt_deg = max_tilt_deg;
  po.seed = seed;
  const std::vector<Pose> poses = sample_board_poses(cam, grid, po);
  const auto object = grid_object_points(grid);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<ViewObservation> measured, projected;
  for (const Pose& pose : poses) {
    ViewObservation m, p;
    for (const auto& x : object) {
      const double nx = noise(rng);
      const double ny = noise(rng);
      const Eigen::Vector2d n(nx, ny);
      m.points_px.push_back(dense_centroid(cam, pose, x.head<2>(), grid.radius_m, 2000) + n);
      p.points_px.push_back(*project(cam, transform(pose, x)) + n);
    }
    measured.push_back(m);
    projected.push_back(p);
  }
  CalibrationOptions o;
  o.bias = BiasCorrection::none;  // the floor and the model-off run
  o.model = cam.model;
  o.compute_covariance = false;
  TruthErrors e;
  const CalibrationResult floor = calibrate(projected, grid, cam.width, cam.height, o);
  const CalibrationResult none = calibrate(measured, grid, cam.width, cam.height, o);
  o.bias = BiasCorrection::model;
  const CalibrationResult model = calibrate(measured, grid, cam.width, cam.height, o);
  EXPECT_TRUE(floor.ok() && none.ok() && model.ok()) << floor.message << none.message << model.message;
  e.floor = projection_error(floor.intrinsics, cam, projected);
  e.none = projection_error(none.intrinsics, cam, measured);
  e.model = projection_error(model.intrinsics, cam, measured);
  // The model's residuals are the noise: RMS of |r| = sqrt(2) * noise_px, less the fitted share.
  EXPECT_LT(model.rms_reprojection_error_px, 1.05 * std::sqrt(2.0) * noise_px);
  EXPECT_GT(none.rms_reprojection_error_px, model.rms_reprojection_error_px);
  return e;
}

TEST(BiasModelCalibration, RemovesThePerspectiveBiasBothWays) {
  GridSpec grid{*parse_grid_size("symmetric:8x6", nullptr)};
  grid.spacing_m = 0.04;
  grid.radius_m = 0.014;  // big dots: ~35-60 px across
  const TruthErrors e = calibrate_three_ways(strong_opencv5(), grid, 60.0, 0.02, 7);
  RecordProperty("floor_px", std::to_string(e.floor));
  RecordProperty("none_px", std::to_string(e.none));
  RecordProperty("model_px", std::to_string(e.model));
  // Same noise, same poses: the model's error is statistically the floor's (factor 2 is
  // the target); without the model the bias dominates, far above the floor.
  // Measured: floor 0.0112, model 0.0109, none 0.101 px.
  EXPECT_LT(e.model, 2.0 * e.floor + 1e-4) << e.floor << " " << e.model;
  EXPECT_GT(e.none, 5.0 * e.model) << e.none << " " << e.model;
}

TEST(BiasModelCalibration, ReportsThePredictedBiasPerPoint) {
  GridSpec grid{*parse_grid_size("asymmetric:4x9", nullptr)};
  grid.spacing_m = 0.03;
  grid.radius_m = 0.008;
  const CameraIntrinsics cam = strong_opencv5();
  PoseSamplingOptions po;
  po.count = 8;
  po.max_tilt_deg = 50.0;
  const std::vector<Pose> poses = sample_board_poses(cam, grid, po);
  const auto object = grid_object_points(grid);
  std::vector<ViewObservation> views;
  for (const Pose& pose : poses) {
    ViewObservation v;
    for (const auto& x : object) v.points_px.push_back(dense_centroid(cam, pose, x.head<2>(), grid.radius_m, 2000));
    views.push_back(v);
  }
  CalibrationOptions o;
  o.bias = BiasCorrection::model;
  const CalibrationResult r = calibrate(views, grid, cam.width, cam.height, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LT(r.rms_reprojection_error_px, 1e-4);  // noise-free: the model explains the data
  ASSERT_EQ(r.bias_px.size(), views.size());
  for (size_t v = 0; v < views.size(); ++v)
    for (size_t i = 0; i < object.size(); ++i) {
      const Eigen::Vector2d truth_bias =
          dense_centroid(cam, poses[v], object[i].head<2>(), grid.radius_m, 2000) -
          *project(cam, transform(poses[v], object[i]));
      EXPECT_LT((r.bias_px[v][i] - truth_bias).norm(), 2e-3) << v << " " << i;
    }
}

}  // namespace
}  // namespace circlecal

namespace circlecal {
namespace {

// End to end on rendered images: tilt up to 60 deg, dots ~25-60 px across, detection with
// the default locator, calibration with the bias model on and off, against the floor (the
// true projected centres plus the locator's measured noise).
TEST(BiasModelCalibration, RenderedTiltedBigDotsEndToEnd) {
  const CameraIntrinsics cam{CameraModel::opencv5, 960, 720, {760.0, 761.0, 481.2, 358.7, -0.12, 0.05, 0, 0, 0}};
  GridSpec grid{*parse_grid_size("symmetric:6x5", nullptr)};
  grid.spacing_m = 0.04;
  grid.radius_m = 0.014;
  PoseSamplingOptions po;
  po.count = 10;
  po.max_tilt_deg = 60.0;
  po.min_fill = 0.5;
  po.max_fill = 0.85;
  po.seed = 3;
  ViewRenderOptions ro;
  ro.blur_sigma_px = 0.6;
  ro.noise.snr_db = 45;
  std::vector<ViewObservation> located, projected;
  double loc_sq = 0.0;
  int n = 0;
  std::uint64_t k = 0;
  for (const Pose& pose : sample_board_poses(cam, grid, po)) {
    ro.noise.seed = 100 + k++;
    const RenderedView v = render_grid_view(cam, pose, grid, ro);
    const GridObservation obs = detect_grid(v.image, grid, GridDetectOptions{});
    if (!obs.found()) continue;
    ViewObservation p;
    for (size_t i = 0; i < v.dots.size(); ++i) {
      double best = 1e300;  // our canonical order may start at another corner
      for (const RenderedDot& d : v.dots) best = std::min(best, (obs.points_px[i] - d.region_centroid_px).squaredNorm());
      loc_sq += best;
      ++n;
      p.points_px.push_back(v.dots[i].projected_center_px);
    }
    located.push_back({obs.points_px});
    projected.push_back(p);
  }
  ASSERT_GE(located.size(), 8u);
  const double locator_rms = std::sqrt(loc_sq / n);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, locator_rms / std::sqrt(2.0));
  for (auto& v : projected)
    for (auto& p : v.points_px) {
      const double nx = noise(rng);
      const double ny = noise(rng);
      p += Eigen::Vector2d(nx, ny);
    }
  CalibrationOptions o;
  o.bias = BiasCorrection::none;  // the floor and the model-off run
  o.compute_covariance = false;
  const CalibrationResult floor = calibrate(projected, grid, cam.width, cam.height, o);
  const CalibrationResult none = calibrate(located, grid, cam.width, cam.height, o);
  o.bias = BiasCorrection::model;
  const CalibrationResult model = calibrate(located, grid, cam.width, cam.height, o);
  ASSERT_TRUE(floor.ok() && none.ok() && model.ok());
  const double e_floor = projection_error(floor.intrinsics, cam, projected);
  const double e_none = projection_error(none.intrinsics, cam, located);
  const double e_model = projection_error(model.intrinsics, cam, located);
  RecordProperty("locator_rms_px", std::to_string(locator_rms));
  RecordProperty("floor_px", std::to_string(e_floor));
  RecordProperty("none_px", std::to_string(e_none));
  RecordProperty("model_px", std::to_string(e_model));
  // The floor is what this locator's noise allows; the model must stay within the issue's
  // 2x of it, and without the model the error must be far (5x) above the model's.
  EXPECT_LT(e_model, 2.0 * e_floor);
  EXPECT_GT(e_none, 5.0 * e_model);
}

}  // namespace
}  // namespace circlecal

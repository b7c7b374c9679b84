// The fisheye4 start (calib/init.cpp, fisheye_start) on a 170-degree lens, where Zhang on
// raw-pixel homographies does not give a usable focal length (opencv#23962).
#include <circlecal/calibrate.hpp>
#include <circlecal/synth.hpp>

#include "calib/init.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

namespace circlecal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kWidth = 1280, kHeight = 960;

// k1..k4 of an Intel RealSense T265 fisheye (its factory cv::fisheye-style calibration,
// rounded); f chosen so that the image diagonal spans about 170 degrees.
CameraIntrinsics wide_fisheye() {
  CameraIntrinsics c;
  c.model = CameraModel::fisheye4;
  c.width = kWidth;
  c.height = kHeight;
  c.params = {584.0, 585.0, 645.0, 478.0, -0.0027, 0.0386, -0.0365, 0.0056};
  return c;
}

// Diagonal field of view: the angle off the axis of the image corner farthest from (cx, cy),
// twice, found by inverting theta_d(theta) = r / f by bisection.
double diagonal_fov_deg(const CameraIntrinsics& c) {
  const double* k = c.params.data() + 4;
  const double r = std::hypot(std::max(c.params[2], c.width - 1 - c.params[2]),
                              std::max(c.params[3], c.height - 1 - c.params[3]));
  const double theta_d = r / std::sqrt(c.params[0] * c.params[1]);
  double lo = 0.0, hi = kPi / 2.0;
  for (int i = 0; i < 60; ++i) {
    const double t = 0.5 * (lo + hi), t2 = t * t;
    const double d = t * (1 + k[0] * t2 + k[1] * t2 * t2 + k[2] * t2 * t2 * t2 + k[3] * t2 * t2 * t2 * t2);
    (d < theta_d ? lo : hi) = t;
  }
  return 2.0 * lo * 180.0 / kPi;
}

GridSpec board() { return {GridKind::symmetric, 10, 8, 0.03, 0.008}; }  // kind, cols, rows, spacing, radius

struct Set {
  std::vector<ViewObservation> views;
  std::vector<std::vector<Eigen::Vector2d>> points;
  std::vector<Pose> poses;
};

// `count` sampled views, plus (edge_views) boards out towards the corners.
Set make_set(const CameraIntrinsics& camera, std::uint64_t seed, int count = 12, bool edge_views = true) {
  const GridSpec grid = board();
  PoseSamplingOptions po;
  po.count = count;
  po.seed = seed;
  po.max_tilt_deg = 50.0;
  po.min_fill = 0.2;  // small boards reach the edge of the field, where Zhang fails most
  po.max_fill = 0.5;
  Set s;
  s.poses = sample_board_poses(camera, grid, po);
  // Plus boards out towards the image corners, 50-65 degrees off the axis and facing the
  // camera, where the lens departs most from a pinhole (the sampler keeps boards nearer the centre).
  const auto object = grid_object_points(grid);
  const Eigen::Vector3d centre = 0.5 * (object.front() + object.back());
  for (double theta_deg : {50.0, 58.0, 65.0}) {
    if (!edge_views) break;
    for (double phi_deg : {0.0, 36.0, 90.0, 144.0, 180.0, 216.0, 270.0, 324.0}) {
      const double theta = theta_deg * kPi / 180.0, phi = (phi_deg + 3.0 * seed) * kPi / 180.0;
      const Eigen::Vector3d d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
      const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d);
      const Eigen::AngleAxisd aa(q.toRotationMatrix() * Eigen::AngleAxisd(0.3 * seed, Eigen::Vector3d::UnitZ()));
      Pose pose;
      pose.rotation_rad = aa.angle() * aa.axis();
      pose.translation_m = 0.9 * d - rotation_matrix(pose.rotation_rad) * centre;
      bool inside = true;
      for (const auto& p : object) {
        const auto uv = project(camera, transform(pose, p));
        inside = inside && uv && uv->x() > 10 && uv->y() > 10 && uv->x() < kWidth - 11 && uv->y() < kHeight - 11;
      }
      if (inside) s.poses.push_back(pose);
    }
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (const Pose& pose : s.poses) {
    ViewObservation v;
    for (const auto& p : grid_object_points(grid)) {
      const auto uv = project(camera, transform(pose, p));
      EXPECT_TRUE(uv.has_value());
      const double nx = noise(rng);
      const double ny = noise(rng);
      v.points_px.push_back(*uv + Eigen::Vector2d(nx, ny));
    }
    s.points.push_back(v.points_px);
    s.views.push_back(v);
  }
  return s;
}

// Largest angle off the optical axis of any board point in the set, degrees.
double max_off_axis_deg(const Set& s) {
  double m = 0.0;
  for (const Pose& pose : s.poses)
    for (const auto& p : grid_object_points(board())) {
      const Eigen::Vector3d c = transform(pose, p);
      m = std::max(m, std::atan2(std::hypot(c.x(), c.y()), c.z()) * 180.0 / kPi);
    }
  return m;
}

TEST(FisheyeInit, TheTestLensIsWide) {
  const double fov = diagonal_fov_deg(wide_fisheye());
  std::printf("[ fisheye ] diagonal field of view %.1f degrees\n", fov);
  EXPECT_GT(fov, 160.0);
  EXPECT_LT(fov, 180.0);
}

TEST(FisheyeInit, StartsNearTheTruthWherePlainZhangDoesNot) {
  const CameraIntrinsics truth = wide_fisheye();
  const double cx0 = 0.5 * (kWidth - 1), cy0 = 0.5 * (kHeight - 1);
  for (std::uint64_t seed : {3u, 4u, 5u}) {
    SCOPED_TRACE(seed);
    const Set s = make_set(truth, seed);
    ASSERT_GE(s.poses.size(), 16u);
    const auto object = grid_object_points(board());
    const calib::StartValues old_start = calib::pinhole_start(object, s.points, cx0, cy0, std::max(kWidth, kHeight));
    const calib::StartValues start = calib::fisheye_start(object, s.points, cx0, cy0, kWidth, kHeight);
    ASSERT_TRUE(start.ok) << start.message;
    const double f_true = std::sqrt(truth.params[0] * truth.params[1]);
    const double f_new = std::sqrt(start.fx * start.fy);
    // The old start scored through the same stage-1 (equidistant) model it would be refined in.
    const double old_rms = old_start.ok ? calib::equidistant_rms(object, s.points, old_start.fx, old_start.fy, cx0,
                                                                 cy0, old_start.cam_from_board)
                                        : INFINITY;
    std::printf("[ fisheye ] seed %d, %zu views, points up to %.1f deg off axis: plain Zhang %s f %.1f (%+.1f%%), "
                "equidistant RMS %.2f px; fisheye start f %.1f (%+.2f%%), RMS %.2f px\n",
                static_cast<int>(seed), s.poses.size(), max_off_axis_deg(s), old_start.ok ? "ok" : old_start.message.c_str(),
                std::sqrt(old_start.fx * old_start.fy), 100.0 * (std::sqrt(old_start.fx * old_start.fy) / f_true - 1.0),
                old_rms, f_new, 100.0 * (f_new / f_true - 1.0), start.rms_px);
    // The start leaves k1..k4 out, which moves the edge of this lens by a few px: the
    // equidistant f lands within a few percent and below 1 px RMS. Plain Zhang starts from
    // 60-160 px RMS (its f is 5-50% off, either way, depending on where the boards are).
    EXPECT_LT(std::abs(f_new / f_true - 1.0), 0.03);
    EXPECT_LT(start.rms_px, 2.0);
    EXPECT_GT(old_rms, 20.0 * start.rms_px);
    EXPECT_GT(old_rms, 30.0);
  }
}

// Four sampled views, seed 3: plain Zhang starts at fx = 147 (-75%), and calibrate() from that
// start (the code before fisheye_start, measured on this very set) ended in a false minimum,
// "converged" at fx = 157.6 with an RMS of 107 px. From the fisheye start it finds the truth.
TEST(FisheyeInit, FewViewsWherePlainZhangEndsInAFalseMinimum) {
  const CameraIntrinsics truth = wide_fisheye();
  const Set s = make_set(truth, 3, 4, false);
  ASSERT_EQ(s.views.size(), 4u);
  const double cx0 = 0.5 * (kWidth - 1), cy0 = 0.5 * (kHeight - 1);
  const auto object = grid_object_points(board());
  const calib::StartValues old_start = calib::pinhole_start(object, s.points, cx0, cy0, std::max(kWidth, kHeight));
  ASSERT_TRUE(old_start.ok) << old_start.message;
  EXPECT_LT(old_start.fx, 0.5 * truth.params[0]);
  CalibrationOptions options;
  options.bias = BiasCorrection::none;  // projected centres: the plain model
  options.model = CameraModel::fisheye4;
  const CalibrationResult r = calibrate(s.views, board(), kWidth, kHeight, options);
  ASSERT_EQ(r.status, CalibrationStatus::converged) << r.message;
  std::printf("[ fisheye ] 4 views: plain Zhang f %.1f; calibrate fx %.3f (%+.4f%%), RMS %.4f px\n", old_start.fx,
              r.intrinsics.params[0], 100.0 * (r.intrinsics.params[0] / truth.params[0] - 1.0),
              r.rms_reprojection_error_px);
  EXPECT_LT(std::abs(r.intrinsics.params[0] / truth.params[0] - 1.0), 0.005);
  EXPECT_LT(std::abs(r.intrinsics.params[1] / truth.params[1] - 1.0), 0.005);
  EXPECT_LT(r.rms_reprojection_error_px, 0.08);
}

TEST(FisheyeInit, CalibrateConvergesToTheTruth) {
  const CameraIntrinsics truth = wide_fisheye();
  for (std::uint64_t seed : {3u, 4u, 5u}) {
    SCOPED_TRACE(seed);
    const Set s = make_set(truth, seed);
    ASSERT_GE(s.views.size(), 16u);
    CalibrationOptions options;
    options.bias = BiasCorrection::none;  // projected centres: the plain model
    options.model = CameraModel::fisheye4;
    const CalibrationResult r = calibrate(s.views, board(), kWidth, kHeight, options);
    ASSERT_EQ(r.status, CalibrationStatus::converged) << r.message;
    std::printf("[ fisheye ] seed %d: fx %.3f (truth %.1f, %+.4f%%), fy %.3f, RMS %.4f px\n", static_cast<int>(seed),
                r.intrinsics.params[0], truth.params[0], 100.0 * (r.intrinsics.params[0] / truth.params[0] - 1.0),
                r.intrinsics.params[1], r.rms_reprojection_error_px);
    EXPECT_LT(std::abs(r.intrinsics.params[0] / truth.params[0] - 1.0), 0.005);
    EXPECT_LT(std::abs(r.intrinsics.params[1] / truth.params[1] - 1.0), 0.005);
    EXPECT_LT(r.rms_reprojection_error_px, 0.08);  // 0.05 px per coordinate: 0.05 * sqrt(2) = 0.071 per point
    ASSERT_EQ(r.param_stddev.size(), 8u);
    for (int i = 0; i < 8; ++i)
      EXPECT_LT(std::abs(r.intrinsics.params[i] - truth.params[i]), 5.0 * r.param_stddev[i]) << "param " << i;
  }
}

}  // namespace
}  // namespace circlecal

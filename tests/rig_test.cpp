// calibrate_rig(): synthetic rigs whose points are the bias model's predicted centres
// (circle_image.hpp: what a centroid-type locator measures) plus Gaussian noise, checked
// against the true extrinsics and intrinsics with the solve's own sigma.

#include <circlecal/circle_image.hpp>
#include <circlecal/rig.hpp>
#include <circlecal/synth.hpp>

#include <gtest/gtest.h>

#include "covariance_check.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <random>

namespace circlecal {
namespace {

GridSpec rig_grid() { return {GridKind::symmetric, 8, 6, 0.03, 0.009}; }

CameraIntrinsics rgb() {
  return CameraIntrinsics{CameraModel::opencv5, 1280, 1024, {1100.0, 1098.0, 641.0, 510.0, -0.12, 0.05, 0.0008, -0.0004, 0.0}};
}
CameraIntrinsics thermal() {
  return CameraIntrinsics{CameraModel::opencv4, 640, 512, {560.0, 561.0, 322.0, 254.0, -0.2, 0.1, 0.0005, 0.0003}};
}
CameraIntrinsics fisheye() {
  return CameraIntrinsics{CameraModel::fisheye4, 1024, 1024, {520.0, 519.0, 513.0, 510.0, 0.02, -0.01, 0.003, -0.0008}};
}

// cam_from_ref of a camera at `centre_m` in the reference frame, turned by `yaw_deg` about y.
Pose mounted(const Eigen::Vector3d& centre_m, double yaw_deg, double pitch_deg = 0.0) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pitch_deg * M_PI / 180.0, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  const Eigen::AngleAxisd aa(r);
  return {aa.angle() * aa.axis(), -r * centre_m};
}

struct Rig {
  std::vector<CameraIntrinsics> cameras;
  std::vector<Pose> cam_from_ref;  // truth; camera 0's is the identity
  std::vector<Pose> ref_from_board;
};

// Board poses that camera 0 sees whole.
Rig make_rig(std::vector<CameraIntrinsics> cameras, std::vector<Pose> cam_from_ref, int instants, std::uint64_t seed) {
  PoseSamplingOptions po;
  po.count = instants;
  po.seed = seed;
  po.max_tilt_deg = 40.0;
  po.min_fill = 0.3;
  po.max_fill = 0.55;
  po.border_margin_px = 60.0;
  Rig rig{std::move(cameras), std::move(cam_from_ref), {}};
  rig.ref_from_board = sample_board_poses(rig.cameras[0], rig_grid(), po);
  return rig;
}

// Each camera's views: the predicted measured centres + N(0, noise^2); a camera does not
// see an instant (empty view) when a dot falls within 10 px of its image border. warp_m:
// the board bent as mrcal's calobject_warp (reprojection_cost.hpp's WarpedCost).
std::vector<RigCameraInput> observe(const Rig& rig, double noise_px, std::uint64_t seed,
                                    const Eigen::Vector2d& warp_m = Eigen::Vector2d::Zero()) {
  const GridSpec grid = rig_grid();
  const auto object = grid_object_points(grid);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<RigCameraInput> out;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const CameraIntrinsics& cam = rig.cameras[c];
    RigCameraInput in;
    in.name = "cam" + std::to_string(c);
    in.width = cam.width;
    in.height = cam.height;
    in.options.model = cam.model;
    for (const Pose& ref_from_board : rig.ref_from_board) {
      const Pose cam_from_board = compose(rig.cam_from_ref[c], ref_from_board);
      ViewObservation v;
      for (const auto& p : object) {
        const double u = 2.0 * p.x() / ((grid.cols - 1) * grid.spacing_m) - 1.0;
        const double w = 2.0 * p.y() / ((grid.rows - 1) * grid.spacing_m) - 1.0;
        Pose bent = cam_from_board;  // the board frame moved along its z by the warp here
        bent.translation_m += rotation_matrix(bent.rotation_rad) *
                              Eigen::Vector3d(0.0, 0.0, warp_m.x() * (1 - u * u) + warp_m.y() * (1 - w * w));
        const auto uv = predicted_circle_centre(cam, bent, p.head<2>(), grid.radius_m);
        if (!uv || uv->x() < 10 || uv->y() < 10 || uv->x() > cam.width - 11 || uv->y() > cam.height - 11) {
          v.points_px.clear();
          break;
        }
        const double nx = noise(rng);
        const double ny = noise(rng);
        v.points_px.push_back(*uv + Eigen::Vector2d(nx, ny));
      }
      in.views.push_back(v);
    }
    out.push_back(in);
  }
  return out;
}

RigOptions bias_options() {
  RigOptions o;
  o.solve.bias = BiasCorrection::model;
  return o;
}

// Per extrinsic parameter of camera c: (estimate - truth) / sigma.
std::array<double, 6> normalised_errors(const RigResult& r, const Rig& rig, size_t c) {
  const Pose& est = r.cameras[c].cam_from_ref;
  const Pose& truth = rig.cam_from_ref[c];
  std::array<double, 6> z{};
  for (int k = 0; k < 3; ++k) {
    z[k] = (est.rotation_rad[k] - truth.rotation_rad[k]) / r.cameras[c].cam_from_ref_stddev[k];
    z[3 + k] = (est.translation_m[k] - truth.translation_m[k]) / r.cameras[c].cam_from_ref_stddev[3 + k];
  }
  return z;
}

void expect_extrinsics_within(const RigResult& r, const Rig& rig, double k_sigma) {
  for (size_t c = 1; c < rig.cameras.size(); ++c) {
    const auto z = normalised_errors(r, rig, c);
    for (int k = 0; k < 6; ++k) {
      EXPECT_GT(r.cameras[c].cam_from_ref_stddev[k], 0.0);
      EXPECT_LT(std::abs(z[k]), k_sigma) << "camera " << c << " extrinsic " << k;
    }
  }
}

void expect_intrinsics_within(const RigResult& r, const Rig& rig, double k_sigma) {
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const CalibrationResult& cal = r.cameras[c].calibration;
    ASSERT_EQ(cal.param_stddev.size(), rig.cameras[c].params.size());
    for (int i = 0; i < 4; ++i)
      EXPECT_LT(std::abs(cal.intrinsics.params[i] - rig.cameras[c].params[i]), k_sigma * cal.param_stddev[i])
          << "camera " << c << " param " << i;
  }
}

TEST(Rig, TwoCamerasRgbAndThermal) {
  const Rig rig = make_rig({rgb(), thermal()}, {Pose{}, mounted({0.08, 0.0, 0.0}, -2.0)}, 10, 3);
  const auto inputs = observe(rig, 0.05, 4);
  const RigResult r = calibrate_rig(inputs, rig_grid(), bias_options());
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.cameras.size(), 2u);
  EXPECT_EQ(r.cameras[1].name, "cam1");
  expect_extrinsics_within(r, rig, 4.0);
  expect_intrinsics_within(r, rig, 4.0);
  // The noise is 0.05 px per coordinate: the fit's estimate of it is close.
  EXPECT_NEAR(r.observation_sigma_px, 0.05, 0.01);
  for (double s : r.cameras[0].cam_from_ref_stddev) EXPECT_EQ(s, 0.0);
  // The rig knows more than either camera alone: no intrinsic sigma grows.
  for (size_t c = 0; c < 2; ++c) {
    std::vector<ViewObservation> seen;
    for (const auto& v : inputs[c].views)
      if (!v.points_px.empty()) seen.push_back(v);
    CalibrationOptions alone_options = bias_options().solve;
    alone_options.model = inputs[c].options.model;
    const CalibrationResult alone = calibrate(seen, rig_grid(), inputs[c].width, inputs[c].height, alone_options);
    ASSERT_TRUE(alone.ok()) << alone.message;
    for (size_t i = 0; i < alone.param_stddev.size(); ++i)
      EXPECT_LT(r.cameras[c].calibration.param_stddev[i], 1.05 * alone.param_stddev[i]) << "camera " << c << " param " << i;
  }
  // Each camera's calibration is the joint solution seen from it.
  for (size_t c = 0; c < 2; ++c) {
    const CalibrationResult& cal = r.cameras[c].calibration;
    EXPECT_TRUE(cal.ok());
    EXPECT_GT(cal.projection_sigma_rms_px, 0.0);
    for (size_t i = 0; i < inputs[c].views.size(); ++i) {
      EXPECT_EQ(cal.view_used[i], !inputs[c].views[i].points_px.empty());
      if (!cal.view_used[i]) continue;
      const Pose want = compose(r.cameras[c].cam_from_ref, r.ref_from_board[i]);
      EXPECT_LT((cal.cam_from_board[i].translation_m - want.translation_m).norm(), 1e-9);
    }
  }
}

// Over the rigs of seeds [first, last) (make_rig's 2-camera rig, `inputs` its views, `check`
// on each result): the RMS of camera 1's extrinsic errors over their sigma, which must be
// near 1 when the sigma means what it says.
void expect_plausible_sigma(std::uint64_t first, std::uint64_t last,
                            const std::function<std::vector<RigCameraInput>(const Rig&, std::uint64_t)>& inputs,
                            const std::function<void(const RigResult&)>& check = {}) {
  double sum_sq = 0.0;
  int n = 0;
  for (std::uint64_t seed = first; seed < last; ++seed) {
    const Rig rig = make_rig({rgb(), thermal()}, {Pose{}, mounted({0.1, 0.01, 0.0}, 3.0)}, 8, seed);
    const RigResult r = calibrate_rig(inputs(rig, seed), rig_grid(), bias_options());
    ASSERT_TRUE(r.ok()) << r.message;
    if (check) check(r);
    for (double z : normalised_errors(r, rig, 1)) sum_sq += z * z, ++n;
  }
  const double rms_z = std::sqrt(sum_sq / n);
  ::testing::Test::RecordProperty("rms_error_over_sigma", std::to_string(rms_z));
  EXPECT_GT(rms_z, 0.5);
  EXPECT_LT(rms_z, 1.6);
}

// The extrinsics' sigma means what it says: over seeds, (error / sigma) has an RMS near 1.
TEST(Rig, ExtrinsicSigmaIsPlausible) {
  expect_plausible_sigma(10, 16, [](const Rig& rig, std::uint64_t seed) { return observe(rig, 0.1, seed * 7); });
}

// Cameras with different noise (a thermal camera's centres are worse) are weighted by it:
// each camera's sigma is its own, and the extrinsics' sigma still means what it says.
TEST(Rig, CamerasWithDifferentNoise) {
  expect_plausible_sigma(
      70, 74,
      [](const Rig& rig, std::uint64_t seed) {
        auto inputs = observe(rig, 0.03, seed * 7);
        inputs[1] = observe(rig, 0.3, seed * 11)[1];
        return inputs;
      },
      [](const RigResult& r) {
        EXPECT_NEAR(r.cameras[0].calibration.observation_sigma_px, 0.03, 0.006);
        EXPECT_NEAR(r.cameras[1].calibration.observation_sigma_px, 0.3, 0.06);
      });
}

// Unweighted (cv::stereoCalibrate's problem): one sigma for every camera.
TEST(Rig, UnweightedCamerasShareOneSigma) {
  const Rig rig = make_rig({rgb(), thermal()}, {Pose{}, mounted({0.1, 0.01, 0.0}, 3.0)}, 8, 81);
  auto inputs = observe(rig, 0.03, 82);
  inputs[1] = observe(rig, 0.3, 83)[1];
  RigOptions o = bias_options();
  o.weight_by_camera_noise = false;
  const RigResult r = calibrate_rig(inputs, rig_grid(), o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.cameras[0].calibration.observation_sigma_px, r.cameras[1].calibration.observation_sigma_px);
  EXPECT_GT(r.observation_sigma_px, 0.1);  // between the two cameras' noise
  EXPECT_LT(r.observation_sigma_px, 0.3);
}

// Three models and resolutions; instants seen by only some cameras, one not by camera 0.
TEST(Rig, ThreeCamerasWithPartialInstants) {
  const Rig rig = make_rig({rgb(), fisheye(), thermal()},
                           {Pose{}, mounted({-0.06, 0.0, 0.0}, 2.0), mounted({0.05, 0.03, 0.0}, -1.5, 1.0)}, 12, 21);
  auto inputs = observe(rig, 0.05, 22);
  for (int i : {0, 1, 2}) inputs[2].views[i] = {};
  for (int i : {5, 6}) inputs[1].views[i] = {};
  inputs[0].views[9] = {};  // instant 9: its board pose comes from camera 1 or 2
  const RigResult r = calibrate_rig(inputs, rig_grid(), bias_options());
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_TRUE(r.instant_used[9]);
  EXPECT_FALSE(r.cameras[0].calibration.view_used[9]);
  EXPECT_FALSE(r.cameras[2].calibration.view_used[1]);
  expect_extrinsics_within(r, rig, 4.0);
  expect_intrinsics_within(r, rig, 4.0);
  // Instant 9's board pose, seen only through the other cameras, is right.
  EXPECT_LT((r.ref_from_board[9].translation_m - rig.ref_from_board[9].translation_m).norm(), 1e-3);
}

// A camera with a poor start (3 views, 0.3 px noise: its own calibration is far off) is
// pulled to the truth by the board poses the other camera fixes.
TEST(Rig, CameraWithPoorStartConverges) {
  const Rig rig = make_rig({rgb(), thermal()}, {Pose{}, mounted({0.08, 0.0, 0.0}, -2.0)}, 12, 31);
  auto inputs = observe(rig, 0.05, 32);
  const auto noisy = observe(rig, 0.3, 33);
  int kept = 0;
  for (size_t i = 0; i < inputs[1].views.size(); ++i) {
    if (!noisy[1].views[i].points_px.empty() && kept < 3) {
      inputs[1].views[i] = noisy[1].views[i];
      ++kept;
    } else {
      inputs[1].views[i] = {};
    }
  }
  ASSERT_EQ(kept, 3);
  std::vector<ViewObservation> alone;
  for (const auto& v : inputs[1].views)
    if (!v.points_px.empty()) alone.push_back(v);
  const CalibrationResult own = calibrate(alone, rig_grid(), 640, 512, inputs[1].options);
  ASSERT_TRUE(own.ok()) << own.message;
  const RigResult r = calibrate_rig(inputs, rig_grid(), bias_options());
  ASSERT_TRUE(r.ok()) << r.message;
  const double own_error = std::abs(own.intrinsics.params[0] - rig.cameras[1].params[0]);
  const double rig_error = std::abs(r.cameras[1].calibration.intrinsics.params[0] - rig.cameras[1].params[0]);
  EXPECT_LT(rig_error, own_error / 3.0) << "fx alone " << own.intrinsics.params[0] << ", in the rig "
                                        << r.cameras[1].calibration.intrinsics.params[0];
  expect_extrinsics_within(r, rig, 4.0);
  expect_intrinsics_within(r, rig, 4.0);
}

// The rig solved with outlier rounds on (k = 4, 5 rounds), and the number of camera c's
// outliers at instant i.
RigResult with_outlier_rounds(const std::vector<RigCameraInput>& inputs) {
  RigOptions o = bias_options();
  o.solve.outlier_k_sigma = 4.0;
  o.solve.max_outlier_rounds = 5;
  return calibrate_rig(inputs, rig_grid(), o);
}
int outliers_at(const RigResult& r, size_t c, int i) {
  int n = 0;
  for (const PointIndex& p : r.cameras[c].calibration.outliers) n += p.view == i ? 1 : 0;
  return n;
}

// A view of camera 1 taken at another moment (a synchronisation slip): the median start
// ignores it and the outlier rounds drop its points.
TEST(Rig, DesynchronisedViewIsRejected) {
  const Rig rig = make_rig({rgb(), thermal()}, {Pose{}, mounted({0.08, 0.0, 0.0}, -2.0)}, 10, 41);
  auto inputs = observe(rig, 0.05, 42);
  ASSERT_FALSE(inputs[1].views[3].points_px.empty());
  ASSERT_FALSE(inputs[1].views[4].points_px.empty());
  inputs[1].views[3] = inputs[1].views[4];
  const RigResult r = with_outlier_rounds(inputs);
  ASSERT_TRUE(r.ok()) << r.message;
  const int rejected_at_3 = outliers_at(r, 1, 3);
  EXPECT_GT(rejected_at_3, rig_grid().num_points() / 2);
  expect_extrinsics_within(r, rig, 4.0);
}

// An instant only camera 1 saw, its view garbage (every point 20 px off, alternately left
// and right): the screening drops all its points, so its board pose has no residual left.
// The covariance leaves that pose out and stands; the instant is reported unused.
TEST(Rig, ScreenedSoleViewKeepsTheCovariance) {
  const Rig rig = make_rig({rgb(), thermal()}, {Pose{}, mounted({0.08, 0.0, 0.0}, -2.0)}, 10, 41);
  auto inputs = observe(rig, 0.05, 42);
  ASSERT_FALSE(inputs[1].views[3].points_px.empty());
  inputs[0].views[3] = {};
  for (size_t i = 0; i < inputs[1].views[3].points_px.size(); ++i)
    inputs[1].views[3].points_px[i].x() += i % 2 == 0 ? 20.0 : -20.0;
  const RigResult r = with_outlier_rounds(inputs);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(outliers_at(r, 1, 3), rig_grid().num_points());  // the case under test: the whole view dropped
  EXPECT_EQ(r.message.find("covariance unavailable"), std::string::npos) << r.message;
  for (int k = 0; k < 6; ++k) {
    EXPECT_TRUE(std::isfinite(r.cameras[1].cam_from_ref_stddev[k]));
    EXPECT_GT(r.cameras[1].cam_from_ref_stddev[k], 0.0);
  }
  EXPECT_FALSE(r.instant_used[3]);
  EXPECT_FALSE(r.cameras[1].calibration.view_used[3]);
  EXPECT_NE(r.message.find("9 of 10 instants"), std::string::npos) << r.message;
  expect_extrinsics_within(r, rig, 4.0);
}

// The board's flex (calobject_warp) is one pair of parameters shared by every camera.
TEST(Rig, BoardWarpIsRecovered) {
  const Rig rig = make_rig({rgb(), thermal()}, {Pose{}, mounted({0.08, 0.0, 0.0}, -2.0)}, 10, 61);
  const Eigen::Vector2d warp(0.0015, -0.0008);
  RigOptions o = bias_options();
  o.solve.board_warp = true;
  const RigResult r = calibrate_rig(observe(rig, 0.05, 62, warp), rig_grid(), o);
  ASSERT_TRUE(r.ok()) << r.message;
  for (size_t c = 0; c < 2; ++c) {
    const CalibrationResult& cal = r.cameras[c].calibration;
    ASSERT_EQ(cal.calobject_warp_m.size(), 2u);
    ASSERT_EQ(cal.calobject_warp_sigma_m.size(), 2u);
    for (int k = 0; k < 2; ++k)
      EXPECT_LT(std::abs(cal.calobject_warp_m[k] - warp[k]), 4.0 * cal.calobject_warp_sigma_m[k]) << "warp " << k;
  }
  expect_extrinsics_within(r, rig, 4.0);
}

// Each camera's compact covariance (A Sigma A^T of the joint one) against its dense
// full_covariance: param_covariance, the warp sigma, the projection uncertainty.
TEST(Rig, CompactCovarianceMatchesTheDenseOne) {
  const Rig rig = make_rig({rgb(), thermal()}, {Pose{}, mounted({0.08, 0.0, 0.0}, -2.0)}, 10, 61);
  RigOptions o = bias_options();
  o.solve.board_warp = true;
  const RigResult r = calibrate_rig(observe(rig, 0.05, 62, Eigen::Vector2d(0.0015, -0.0008)), rig_grid(), o);
  ASSERT_TRUE(r.ok()) << r.message;
  for (size_t c = 0; c < 2; ++c) test::expect_compact_matches_dense(r.cameras[c].calibration);
}

TEST(Rig, InvalidInputIsAStatusWithAMessage) {
  const Rig rig = make_rig({rgb(), thermal()}, {Pose{}, mounted({0.08, 0.0, 0.0}, -2.0)}, 8, 51);
  const auto inputs = observe(rig, 0.05, 52);
  auto expect_invalid = [&](const std::vector<RigCameraInput>& in, const std::string& words) {
    const RigResult r = calibrate_rig(in, rig_grid(), bias_options());
    EXPECT_EQ(r.status, CalibrationStatus::invalid_input);
    EXPECT_NE(r.message.find(words), std::string::npos) << r.message;
  };
  expect_invalid({inputs[0]}, "at least 2 cameras");
  auto fewer = inputs;
  fewer[1].views.pop_back();
  expect_invalid(fewer, "instants");
  auto unlinked = inputs;
  for (size_t i = 0; i < unlinked[0].views.size(); ++i) (i < 4 ? unlinked[1] : unlinked[0]).views[i] = {};
  expect_invalid(unlinked, "share no usable instant");
  auto same_name = inputs;
  same_name[1].name = same_name[0].name;
  expect_invalid(same_name, "two cameras are named");
  auto short_view = inputs;
  short_view[1].views[2].points_px.resize(5);
  expect_invalid(short_view, "instant 2");
  auto not_finite = inputs;
  ASSERT_FALSE(not_finite[1].views[2].points_px.empty());
  not_finite[1].views[2].points_px[7].x() = std::nan("");
  expect_invalid(not_finite, "instant 2: point 7 is not finite");
  RigOptions bad = bias_options();
  bad.solve.max_iterations = 0;
  EXPECT_EQ(calibrate_rig(inputs, rig_grid(), bad).status, CalibrationStatus::invalid_input);
}

TEST(Rig, KnownIntrinsicsAreHeldAndOnlyThePosesSolved) {
  // stereoCalibrate's CALIB_FIX_INTRINSIC: every intrinsic given (here the truth) and held.
  const Rig rig = make_rig({rgb(), thermal()}, {Pose{}, mounted({0.08, 0.0, 0.0}, -2.0)}, 10, 3);
  auto inputs = observe(rig, 0.05, 4);
  for (size_t c = 0; c < 2; ++c) {
    inputs[c].start_params = rig.cameras[c].params;
    for (int k = 0; k < num_params(rig.cameras[c].model); ++k) inputs[c].options.fixed_params.push_back(k);
  }
  const RigResult r = calibrate_rig(inputs, rig_grid(), bias_options());
  ASSERT_TRUE(r.ok()) << r.message;
  for (size_t c = 0; c < 2; ++c) EXPECT_EQ(r.cameras[c].calibration.intrinsics.params, rig.cameras[c].params);
  expect_extrinsics_within(r, rig, 4.0);
  // Known intrinsics leave less to chance than free ones: the baseline's sigma shrinks.
  const RigResult free_rig = calibrate_rig(observe(rig, 0.05, 4), rig_grid(), bias_options());
  ASSERT_TRUE(free_rig.ok()) << free_rig.message;
  EXPECT_LT(r.cameras[1].cam_from_ref_stddev[3], free_rig.cameras[1].cam_from_ref_stddev[3]);
  // Start values of the wrong length are refused with the camera named.
  inputs[1].start_params.pop_back();
  const RigResult bad = calibrate_rig(inputs, rig_grid(), bias_options());
  EXPECT_EQ(bad.status, CalibrationStatus::invalid_input);
  EXPECT_NE(bad.message.find("cam1"), std::string::npos) << bad.message;
  EXPECT_NE(bad.message.find("start_params"), std::string::npos) << bad.message;
}

}  // namespace
}  // namespace circlecal

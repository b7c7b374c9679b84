// mrcal-style projection uncertainty (projection_diff.hpp): over many noisy synthetic
// calibrations with a known camera, the true projection error, divided by the predicted
// sigma, must behave like a standard normal (68% within 1 sigma, 95% within 2).
#include <circlecal/calibrate.hpp>
#include <circlecal/config.hpp>
#include <circlecal/error.hpp>
#include <circlecal/projection_diff.hpp>
#include <circlecal/synth.hpp>

#include <gtest/gtest.h>

#include "test_util.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

namespace circlecal {
namespace {

CameraIntrinsics true_camera() {
  return CameraIntrinsics{CameraModel::opencv5, 1280, 1024, {910.0, 905.0, 645.0, 478.0, -0.2, 0.08, 0.001, -0.0005, -0.01}};
}

GridSpec board() { return GridSpec{GridKind::symmetric, 10, 8, 0.03, 0.009}; }

// Where the estimated calibration puts the point that the true camera sees at pixel q:
// the point, at `range_m` (0: infinity) along the true ray, in every true board frame,
// mapped back through the estimated poses and averaged (the same "mean-frames" mapping
// the uncertainty linearises), then projected with the estimated intrinsics.
std::optional<Eigen::Vector2d> estimated_projection(const CameraIntrinsics& truth, const std::vector<Pose>& true_poses,
                                                    const CalibrationResult& est, const Eigen::Vector2d& q,
                                                    double range_m) {
  const auto v = unproject(truth, q);
  if (!v) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < true_poses.size(); ++i) {
    const Eigen::Matrix3d r = rotation_matrix(true_poses[i].rotation_rad);
    const Eigen::Matrix3d r_est = rotation_matrix(est.cam_from_board[i].rotation_rad);
    if (range_m > 0.0) {
      const Eigen::Vector3d p_board = r.transpose() * (range_m * *v - true_poses[i].translation_m);
      mean += r_est * p_board + est.cam_from_board[i].translation_m;
    } else {
      mean += r_est * (r.transpose() * *v);
    }
  }
  return project(est.intrinsics, mean / static_cast<double>(true_poses.size()));
}

struct Coverage {
  int within1 = 0, within2 = 0, count = 0;
};

void check_coverage(double range_m) {
  const CameraIntrinsics truth = true_camera();
  const GridSpec grid = board();
  CalibrationOptions options;
  options.model = CameraModel::opencv5;
  options.bias = BiasCorrection::none;
  const std::vector<Eigen::Vector2d> pixels = {{645, 478}, {300, 250}, {1000, 800}, {200, 850}};
  UncertaintyOptions uo;
  uo.range_m = range_m;
  Coverage c;
  const int seeds = 40;
  for (int seed = 1; seed <= seeds; ++seed) {
    PoseSamplingOptions po;
    po.count = 8;
    po.seed = static_cast<std::uint64_t>(seed);
    const std::vector<Pose> poses = sample_board_poses(truth, grid, po);
    const std::vector<ViewObservation> views = test::project_views(truth, grid, poses, 0.3, 1000 + seed);
    ASSERT_EQ(views.size(), poses.size());
    const CalibrationResult est = calibrate(views, grid, truth.width, truth.height, options);
    ASSERT_TRUE(est.ok()) << est.message;
    ASSERT_FALSE(est.compact_covariance.empty());
    for (const Eigen::Vector2d& q : pixels) {
      const auto q_est = estimated_projection(truth, poses, est, q, range_m);
      // The covariance at the estimated camera's pixel of that point (a first-order match).
      const auto var = projection_covariance(est, q, uo);
      ASSERT_TRUE(q_est && var);
      const Eigen::Vector2d e = *q_est - q;
      for (int k = 0; k < 2; ++k) {
        const double z = std::abs(e[k]) / std::sqrt((*var)(k, k));
        c.within1 += z < 1.0;
        c.within2 += z < 2.0;
        ++c.count;
      }
    }
  }
  const double f1 = static_cast<double>(c.within1) / c.count, f2 = static_cast<double>(c.within2) / c.count;
  std::printf("range %g m: %d samples, %.1f%% within 1 sigma, %.1f%% within 2 sigma\n", range_m, c.count, 100 * f1,
              100 * f2);
  EXPECT_NEAR(f1, 0.68, 0.10);
  EXPECT_NEAR(f2, 0.95, 0.05);
}

TEST(Uncertainty, PredictsTheTrueErrorAtInfinity) { check_coverage(0.0); }
TEST(Uncertainty, PredictsTheTrueErrorAtTwoMetres) { check_coverage(2.0); }

// The old intrinsics-only figure (rays fixed in the camera frame) overstates the
// uncertainty; the mean-frames one, which lets the frames absorb the implied rotation, is
// smaller; both come from the same covariance.
TEST(Uncertainty, FramesAbsorbTheImpliedRotation) {
  const CameraIntrinsics truth = true_camera();
  const GridSpec grid = board();
  PoseSamplingOptions po;
  po.count = 9;
  const std::vector<Pose> poses = sample_board_poses(truth, grid, po);
  CalibrationOptions options;
  options.bias = BiasCorrection::none;
  const CalibrationResult est =
      calibrate(test::project_views(truth, grid, poses, 0.3, 7), grid, truth.width, truth.height, options);
  ASSERT_TRUE(est.ok());
  CalibrationResult intrinsics_only = est;
  const int n = static_cast<int>(est.intrinsics.params.size());
  CompactCovariance& cov = intrinsics_only.compact_covariance;
  cov.map.bottomRows(cov.size() - n).setZero();
  cov.block.clear();
  cov.block_start.clear();
  const std::vector<Eigen::Vector2d> samples = image_samples(truth.width, truth.height, 64.0);
  const ProjectionUncertainty full = projection_uncertainty(est, samples);
  const ProjectionUncertainty fixed_rays = projection_uncertainty(intrinsics_only, samples);
  std::printf("rms-stdev over the image: %.4f px (mean frames), %.4f px (intrinsics only)\n", full.rms_px,
              fixed_rays.rms_px);
  ASSERT_GT(full.count, 0);
  EXPECT_LT(full.rms_px, fixed_rays.rms_px);
  // calibrate() fills in the figure at infinity over the observed region, where the
  // calibration is best constrained: below the whole image's.
  EXPECT_GT(est.projection_sigma_rms_px, 0.0);
  EXPECT_LT(est.projection_sigma_rms_px, full.rms_px);
}

TEST(Uncertainty, RangeFromTheConfigAndTheCommandLine) {
  const std::string base = "images: [a.png]\ngrid: {kind: symmetric, cols: 4, rows: 3, spacing_m: 0.02, radius_m: 0.005}\n"
                           "camera: {model: opencv5}\noutput: out\n";
  EXPECT_EQ(parse_config(base, "/cfg/run.yaml").uncertainty_range_m, 0.0);
  EXPECT_EQ(parse_config(base + "uncertainty_range_m: null\n", "/cfg/run.yaml").uncertainty_range_m, 0.0);
  EXPECT_EQ(parse_config(base + "uncertainty_range_m: 2.5\n", "/cfg/run.yaml").uncertainty_range_m, 2.5);
  try {
    parse_config(base + "uncertainty_range_m: -1\n", "/cfg/run.yaml");
    ADD_FAILURE() << "a negative range was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/cfg/run.yaml:5:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("uncertainty_range_m"), std::string::npos) << e.what();
  }
  // calibrate --uncertainty-range: report.json says the range, and at 0.3 m (closer than the
  // boards) the figure differs from the one at infinity.
  test::TempDir dir;
  const std::string cfg = std::string(CIRCLECAL_SOURCE_DIR) + "/config/demo.yaml";
  auto run = [&](const std::string& more, const std::string& out) {
    const test::CommandResult r =
        test::run_app("calibrate --config '" + cfg + "' --bias none --out '" + dir.file(out) + "'" + more);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::ifstream in(dir.file(out) + "/report.json");
    return nlohmann::json::parse(in)["projection_uncertainty"];
  };
  const nlohmann::json inf = run("", "inf"), near = run(" --uncertainty-range 0.3", "near");
  EXPECT_TRUE(inf["range_m"].is_null());
  EXPECT_EQ(near["range_m"].get<double>(), 0.3);
  EXPECT_GT(inf["rms_px_observed"].get<double>(), 0.0);
  EXPECT_GT(std::abs(near["rms_px_observed"].get<double>() / inf["rms_px_observed"].get<double>() - 1.0), 0.01);
  EXPECT_GE(inf["rms_px_image"].get<double>(), inf["rms_px_observed"].get<double>() * 0.9);
  EXPECT_EQ(test::run_app("calibrate --config '" + cfg + "' --uncertainty-range -2").exit_code, 2);
}

}  // namespace
}  // namespace circlecal

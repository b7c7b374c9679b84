// mrcal-style board warp (CalibrationOptions::board_warp, reprojection_cost.hpp's
// WarpedCost): synthetic views of a board bent by a known warp.
#include <circlecal/calibrate.hpp>
#include <circlecal/config.hpp>
#include <circlecal/error.hpp>
#include <circlecal/synth.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "test_util.hpp"

namespace circlecal {
namespace {

CameraIntrinsics camera() {
  return CameraIntrinsics{CameraModel::opencv5, 1280, 1024, {910.0, 905.0, 645.0, 478.0, -0.2, 0.08, 0.001, -0.0005, -0.01}};
}

GridSpec board() { return GridSpec{GridKind::symmetric, 10, 8, 0.03, 0.009}; }

// The board's points bent by dz = w0 (1 - u^2) + w1 (1 - v^2) (u, v in [-1, 1] over its
// extent), projected, plus N(0, noise^2) per coordinate.
std::vector<ViewObservation> warped_views(const std::vector<Pose>& poses, double w0, double w1, double noise,
                                          std::uint64_t seed) {
  const GridSpec g = board();
  const std::vector<Eigen::Vector3d> object = grid_object_points(g);
  Eigen::Vector2d lo = object.front().head<2>(), hi = lo;
  for (const auto& o : object) {
    lo = lo.cwiseMin(o.head<2>());
    hi = hi.cwiseMax(o.head<2>());
  }
  std::vector<Eigen::Vector3d> bent;
  for (const auto& o : object) {
    const double u = 2.0 * (o.x() - lo.x()) / (hi.x() - lo.x()) - 1.0;
    const double w = 2.0 * (o.y() - lo.y()) / (hi.y() - lo.y()) - 1.0;
    bent.emplace_back(o.x(), o.y(), w0 * (1 - u * u) + w1 * (1 - w * w));
  }
  return test::project_views(camera(), bent, poses, noise, seed);
}

TEST(BoardWarp, RecoversAKnownWarpWithinItsSigma) {
  PoseSamplingOptions po;
  po.count = 10;
  po.seed = 3;
  const std::vector<Pose> poses = sample_board_poses(camera(), board(), po);
  const double w0 = 0.002, w1 = -0.001;  // 2 mm and -1 mm on a 27 x 21 cm board
  const std::vector<ViewObservation> views = warped_views(poses, w0, w1, 0.2, 11);
  ASSERT_EQ(views.size(), poses.size());
  CalibrationOptions o;
  o.bias = BiasCorrection::none;
  o.board_warp = true;
  const CalibrationResult r = calibrate(views, board(), 1280, 1024, o);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.calobject_warp_m.size(), 2u);
  ASSERT_EQ(r.calobject_warp_sigma_m.size(), 2u);
  std::printf("warp: %.3f +- %.3f mm (true 2), %.3f +- %.3f mm (true -1); fx %.3f\n", 1e3 * r.calobject_warp_m[0],
              1e3 * r.calobject_warp_sigma_m[0], 1e3 * r.calobject_warp_m[1], 1e3 * r.calobject_warp_sigma_m[1],
              r.intrinsics.params[0]);
  EXPECT_NEAR(r.calobject_warp_m[0], w0, 4.0 * r.calobject_warp_sigma_m[0]);
  EXPECT_NEAR(r.calobject_warp_m[1], w1, 4.0 * r.calobject_warp_sigma_m[1]);
  EXPECT_LT(r.calobject_warp_sigma_m[0], 0.25 * std::abs(w0));  // resolved, not just "consistent"
  EXPECT_NEAR(r.intrinsics.params[0], 910.0, 4.0 * r.param_stddev[0]);
  // Without the warp in the model, the same data fit worse and fx is off by more.
  o.board_warp = false;
  const CalibrationResult flat = calibrate(views, board(), 1280, 1024, o);
  ASSERT_TRUE(flat.ok());
  EXPECT_TRUE(flat.calobject_warp_m.empty());
  EXPECT_GT(flat.rms_reprojection_error_px, r.rms_reprojection_error_px);
}

TEST(BoardWarp, AFlatBoardGivesZeroWarp) {
  PoseSamplingOptions po;
  po.count = 10;
  po.seed = 5;
  const std::vector<Pose> poses = sample_board_poses(camera(), board(), po);
  CalibrationOptions o;
  o.bias = BiasCorrection::none;
  o.board_warp = true;
  const CalibrationResult r = calibrate(warped_views(poses, 0.0, 0.0, 0.2, 12), board(), 1280, 1024, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(r.calobject_warp_m[0], 0.0, 4.0 * r.calobject_warp_sigma_m[0]);
  EXPECT_NEAR(r.calobject_warp_m[1], 0.0, 4.0 * r.calobject_warp_sigma_m[1]);
  EXPECT_GT(r.calobject_warp_sigma_m[0], 0.0);
}

TEST(BoardWarp, ConfigKey) {
  const std::string head = "images: [a.png]\ngrid: {kind: symmetric, cols: 4, rows: 3, spacing_m: 0.02, radius_m: 0.005";
  const std::string tail = "}\ncamera: {model: opencv5}\noutput: out\n";
  EXPECT_FALSE(parse_config(head + tail, "/c/r.yaml").calibration.board_warp);
  EXPECT_TRUE(parse_config(head + ", warp: true" + tail, "/c/r.yaml").calibration.board_warp);
  try {
    parse_config(head + ", warp: maybe" + tail, "/c/r.yaml");
    ADD_FAILURE() << "warp: maybe was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("grid.warp: expected true or false"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace circlecal

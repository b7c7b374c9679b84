// calibrate_rig() on a symmetric board that two cameras number differently: the turned
// views are renumbered to camera 0's numbering before the joint solve (rig_numbering.hpp);
// a board without symmetry is left alone.

#include <circlecal/rig.hpp>
#include <circlecal/synth.hpp>

#include "calib/rig_numbering.hpp"
#include "test_util.hpp"

#include <gtest/gtest.h>

namespace circlecal {
namespace {

struct Rig {
  std::vector<RigCameraInput> inputs;
  std::vector<std::vector<ViewObservation>> truth;  // per camera, per instant: the true numbering
  Pose right_from_ref{{0.0, 0.03, 0.0}, {-0.03, 0.0, 0.0}};
};

Rig make_rig(const GridSpec& grid) {
  CameraIntrinsics cam{CameraModel::opencv5, 640, 480, {560, 560, 320, 240, -0.2, 0.05, 0.0, 0.0, 0.0}};
  PoseSamplingOptions po;
  po.count = 8;
  po.min_fill = 0.25;
  po.max_fill = 0.4;
  po.seed = 5;
  const std::vector<Pose> ref_from_board = sample_board_poses(cam, grid, po);
  Rig rig;
  for (const Pose& cam_from_ref : {Pose{}, rig.right_from_ref}) {
    std::vector<Pose> poses;
    for (const Pose& p : ref_from_board) poses.push_back(compose(cam_from_ref, p));
    RigCameraInput in;
    in.name = rig.inputs.empty() ? "left" : "right";
    in.width = cam.width;
    in.height = cam.height;
    in.options.model = cam.model;
    in.views = test::project_views(cam, grid, poses, 0.02, 11 + rig.inputs.size());
    rig.truth.push_back(in.views);
    rig.inputs.push_back(in);
  }
  return rig;
}

RigOptions plain_options() {
  RigOptions o;
  o.solve.bias = BiasCorrection::none;  // the views are projected centres
  return o;
}

TEST(RigNumbering, RenumbersTheTurnedViewsOfASymmetricBoard) {
  const GridSpec grid{{GridKind::symmetric, 7, 5}, 0.02, 0.006};
  const auto syms = grid_symmetries(grid);
  ASSERT_EQ(syms.size(), 2u);  // identity and the 180 degree turn
  Rig rig = make_rig(grid);
  ASSERT_EQ(rig.inputs[1].views.size(), 8u);
  // The right camera numbers the board turned at instants 1, 4 and 6 (as order_grid may):
  // what it calls point k is the true point perm[k].
  for (int i : {1, 4, 6}) {
    ViewObservation& v = rig.inputs[1].views[static_cast<std::size_t>(i)];
    const ViewObservation t = v;
    for (std::size_t k = 0; k < syms[1].size(); ++k) v.points_px[k] = t.points_px[static_cast<std::size_t>(syms[1][k])];
  }
  const RigResult r = calibrate_rig(rig.inputs, grid, plain_options());
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.renumbered, 3);
  for (std::size_t c = 0; c < 2; ++c)
    for (std::size_t i = 0; i < 8; ++i)
      for (std::size_t k = 0; k < r.cameras[c].views[i].points_px.size(); ++k)
        ASSERT_EQ(r.cameras[c].views[i].points_px[k], rig.truth[c][i].points_px[k]) << "camera " << c << " instant " << i;
  EXPECT_EQ(r.cameras[1].view_symmetry[4], 1);
  EXPECT_EQ(r.cameras[1].view_symmetry[3], 0);
  // The joint solve sees one board: every view is used, at the noise (0.02 px per axis).
  for (std::size_t c = 0; c < 2; ++c)
    for (std::size_t i = 0; i < 8; ++i) EXPECT_TRUE(r.cameras[c].calibration.view_used[i]) << c << " " << i;
  EXPECT_LT(r.rms_reprojection_error_px, 0.04);
  EXPECT_LT((r.cameras[1].cam_from_ref.translation_m - rig.right_from_ref.translation_m).norm(), 1e-3);
}

TEST(RigNumbering, LeavesABoardWithoutSymmetryAlone) {
  const GridSpec grid{{GridKind::asymmetric, 4, 7}, 0.015, 0.005};  // odd rows: no symmetry
  ASSERT_EQ(grid_symmetries(grid).size(), 1u);
  const Rig rig = make_rig(grid);
  const RigResult r = calibrate_rig(rig.inputs, grid, plain_options());
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.renumbered, 0);
  EXPECT_EQ(r.cameras[1].views[2].points_px, rig.inputs[1].views[2].points_px);
  EXPECT_EQ(r.cameras[1].view_symmetry, std::vector<int>(8, 0));
}

// The choice itself: an instant the consensus disagrees with under every symmetry (a
// slipped view) takes the nearest, and instants a camera lacks stay 0.
TEST(RigNumbering, ChoosesBySymmetryAgainstTheConsensus) {
  const GridSpec grid{{GridKind::symmetric, 6, 4}, 0.02, 0.006};
  const calib::BoardSymmetries syms = calib::board_symmetries(grid);
  ASSERT_EQ(syms.turn.size(), 2u);
  // The 180 degree turn maps every object point k to perm[k].
  const auto obj = grid_object_points(grid);
  for (std::size_t k = 0; k < obj.size(); ++k)
    EXPECT_LT((syms.turn[1] * obj[k] - obj[static_cast<std::size_t>(syms.perm[1][k])]).norm(), 1e-12);
  const Eigen::Isometry3d right_from_left = isometry_of({{0.0, 0.05, 0.0}, {-0.06, 0.0, 0.0}});
  std::vector<std::optional<Eigen::Isometry3d>> left(6), right(6);
  for (int i = 0; i < 6; ++i) {
    if (i == 5) continue;  // neither sees instant 5
    left[i] = isometry_of({{0.1 * i, 0.2, 0.05}, {0.01 * i, 0.0, 0.5}});
    right[i] = right_from_left * *left[i];
  }
  right[2] = *right[2] * syms.turn[1];  // numbered turned
  left[3].reset();                      // only the right camera saw instant 3
  const std::vector<int> s = calib::choose_symmetries(syms, left, right);
  EXPECT_EQ(s, (std::vector<int>{0, 0, 1, 0, 0, 0}));
}

}  // namespace
}  // namespace circlecal

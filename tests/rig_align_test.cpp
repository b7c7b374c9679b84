// align_rig_views(): a symmetric board numbered differently by two cameras is renumbered
// to camera 0's numbering; a board without symmetry is left alone.

#include <circlecal/rig_align.hpp>
#include <circlecal/synth.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>

namespace circlecal {
namespace {

struct Rig {
  std::vector<RigCameraInput> inputs;
  std::vector<std::vector<ViewObservation>> truth;  // per camera, per instant: the true numbering
};

Rig make_rig(const GridSpec& grid) {
  CameraIntrinsics cam{CameraModel::opencv5, 640, 480, {560, 560, 320, 240, -0.2, 0.05, 0.0, 0.0, 0.0}};
  PoseSamplingOptions po;
  po.count = 8;
  po.min_fill = 0.25;
  po.max_fill = 0.4;
  po.seed = 5;
  const std::vector<Pose> ref_from_board = sample_board_poses(cam, grid, po);
  const Pose right_from_ref{{0.0, 0.03, 0.0}, {-0.03, 0.0, 0.0}};
  Rig rig;
  for (const Pose& cam_from_ref : {Pose{}, right_from_ref}) {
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

TEST(RigAlign, RenumbersTheTurnedViewsOfASymmetricBoard) {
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
  CalibrationOptions solve;
  const RigAlignment a = align_rig_views(rig.inputs, grid, solve);
  EXPECT_EQ(a.renumbered, 3);
  for (std::size_t c = 0; c < 2; ++c)
    for (std::size_t i = 0; i < 8; ++i)
      for (std::size_t k = 0; k < a.cameras[c].views[i].points_px.size(); ++k)
        ASSERT_EQ(a.cameras[c].views[i].points_px[k], rig.truth[c][i].points_px[k]) << "camera " << c << " instant " << i;
  EXPECT_EQ(a.symmetry[1][4], 1);
  EXPECT_EQ(a.symmetry[1][3], 0);
}

TEST(RigAlign, LeavesABoardWithoutSymmetryAlone) {
  const GridSpec grid{{GridKind::asymmetric, 4, 7}, 0.015, 0.005};  // odd rows: no symmetry
  ASSERT_EQ(grid_symmetries(grid).size(), 1u);
  const Rig rig = make_rig(grid);
  const RigAlignment a = align_rig_views(rig.inputs, grid, CalibrationOptions{});
  EXPECT_EQ(a.renumbered, 0);
  EXPECT_EQ(a.cameras[1].views[2].points_px, rig.inputs[1].views[2].points_px);
}

}  // namespace
}  // namespace circlecal

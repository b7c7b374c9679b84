#pragma once
// Calibration of a camera rig: N >= 2 cameras that observe the same board at the same
// instants, solved as one problem (every camera's intrinsics, each camera's pose in the
// reference frame, one board pose per instant, the bias model in every camera).
//
// Frames: the reference frame is camera 0's. cam_from_ref maps a point in the reference
// frame into camera c's frame (x_c = R x_ref + t), which is mrcal's rt_cam_ref; camera 0's
// is the identity. ref_from_board is the board's pose at an instant, so camera c sees the
// board through cam_from_ref[c] * ref_from_board[instant]. The library prints nothing.

#include <circlecal/calibrate.hpp>
#include <circlecal/camera.hpp>
#include <circlecal/grid.hpp>

#include <array>
#include <string>
#include <vector>

namespace circlecal {

// One camera's input. views has one entry per instant, the same count for every camera;
// a view with no points (points_px empty) means the camera did not see the grid then. A
// partial view marks its missing points in ViewObservation::present.
struct RigCameraInput {
  std::string name;
  int width = 0;   // image size, pixels
  int height = 0;
  // This camera's lens model and what it holds fixed (model, fixed_params, fix_*). The
  // solve settings (loss, outliers, iterations, covariance, bias, warp) come from
  // RigOptions::solve.
  CalibrationOptions options;
  std::vector<ViewObservation> views;
  // Optional, num_params(options.model) values: the camera's intrinsics start here instead
  // of at its own calibration (which still gives its start poses). With every parameter in
  // options.fixed_params they are held there and only the poses are solved: intrinsics
  // known from an earlier calibration (cv::stereoCalibrate's CALIB_FIX_INTRINSIC).
  std::vector<double> start_params;
};

struct RigOptions {
  CalibrationOptions solve;  // its model and fix_* fields are ignored (per camera instead)
  // Weight each camera's residuals by its own noise (relative to camera 0's, estimated from
  // its residuals). false: every residual weighs the same (the problem cv::stereoCalibrate
  // solves).
  bool weight_by_camera_noise = true;
  bool IsValid(std::string* error) const;
};

struct RigCameraResult {
  std::string name;
  // This camera's part of the joint solution: intrinsics and their sigma, cam_from_board
  // per instant (cam_from_ref * ref_from_board; a zero pose where the camera did not see
  // the grid), view_used per instant, residuals, bias_px, outliers, per-view RMS.
  CalibrationResult calibration;
  Pose cam_from_ref;  // identity for camera 0
  // The views as solved, per instant: the input's, except that on a board with rotational
  // symmetry each view is renumbered to camera 0's numbering of the board (order_grid()
  // picks point 0 per image, so two cameras may number one board differently).
  std::vector<ViewObservation> views;
  // Per instant, the index into grid_symmetries(grid) the view was renumbered by (0: as given).
  std::vector<int> view_symmetry;
  // sigma of cam_from_ref: rotation_rad x y z, then translation_m x y z; zeros for camera 0.
  std::array<double, 6> cam_from_ref_stddev{};
};

struct RigResult {
  CalibrationStatus status = CalibrationStatus::invalid_input;
  std::string message;
  bool converged = false;
  std::vector<RigCameraResult> cameras;  // input order
  std::vector<Pose> ref_from_board;      // per instant; zero pose where unused
  std::vector<bool> instant_used;        // some camera's view of it is in the solve
  double rms_reprojection_error_px = 0.0;  // over every inlier point of every camera
  // The residuals' sigma in camera 0's pixels: each camera's residuals are weighted by its
  // own noise relative to camera 0's (its RMS); each calibration.observation_sigma_px is
  // that camera's own.
  double observation_sigma_px = 0.0;
  std::string solver_summary;
  int iterations = 0;
  int renumbered = 0;  // views renumbered to camera 0's numbering of a symmetric board
  bool ok() const { return status == CalibrationStatus::converged; }
};

// Calibrates the rig. Needs >= 2 cameras with unique non-empty names, the same number of
// instants in each, each camera with >= 3 usable views (it is first calibrated alone), and
// every camera linked to camera 0 by at least one instant both see (directly or through
// other cameras); otherwise invalid_input (or the failing camera's status) with a message
// naming the camera. On a board with rotational symmetry each camera's views are first
// renumbered to camera 0's numbering (RigCameraResult::views, view_symmetry), from the
// relative poses of the cameras' own calibrations. Method: docs/rig_calibration.md.
RigResult calibrate_rig(const std::vector<RigCameraInput>& cameras, const GridSpec& grid, const RigOptions& options);

}  // namespace circlecal

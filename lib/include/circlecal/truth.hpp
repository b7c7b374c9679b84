#pragma once
// The renderer's ground truth, written beside rendered images as JSON ("truth.json"):
// the true camera, the grid, each view's pose and each dot's true centres.

#include <circlecal/camera.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/synth.hpp>

#include <string>
#include <vector>

namespace circlecal {

struct ViewTruth {
  std::string image;     // file name, relative to the truth file's directory
  Pose cam_from_board;
  std::vector<RenderedDot> dots;  // canonical grid order
};

struct RenderTruth {
  CameraIntrinsics camera;
  GridSpec grid;
  Polarity polarity = Polarity::dark;
  double blur_sigma_px = 0.0;
  double snr_db = 0.0;  // infinity when noise-free (written as null)
  PhotometricOptions photometric;  // the stress applied (synth.hpp); absent in a file: none
  std::vector<ViewTruth> views;
};

// Throw circlecal::Error naming the file on failure. Writing is atomic.
void write_truth(const std::string& path, const RenderTruth& truth);
RenderTruth read_truth(const std::string& path);

// A rendered rig's truth (`calib_circles render rig`; docs/rigs.md): its own file format
// (circlecal-rig-truth-1), the board's pose per instant in the reference frame (camera
// 0's) and per camera its pose in that frame and its single-camera truth.
struct RigCameraTruth {
  std::string name;
  Pose cam_from_ref;  // x_cam = R x_ref + t (mrcal's rt_cam_ref); identity for camera 0
  // Its camera, grid, render settings and views; view images relative to the rig truth's
  // directory; a view's cam_from_board is cam_from_ref * ref_from_board[its instant].
  RenderTruth truth;
  std::vector<int> instants;  // per view of truth.views: its instant
};

struct RigTruth {
  std::vector<Pose> ref_from_board;  // per instant
  std::vector<RigCameraTruth> cameras;
};

void write_rig_truth(const std::string& path, const RigTruth& truth);
RigTruth read_rig_truth(const std::string& path);

}  // namespace circlecal

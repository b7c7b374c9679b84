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

}  // namespace circlecal

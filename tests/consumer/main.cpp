// Renders a few views of a circle grid through a known camera, detects the grid in each
// image and calibrates; prints fx and exits 0 only if it is within 1% of the true value.
#include <circlecal/circlecal.hpp>  // the whole library, as an installed program includes it

#include <cmath>
#include <cstdio>

int main() {
  using namespace circlecal;
  const GridSpec grid{GridKind::symmetric, 10, 8, 0.025, 0.0075};  // kind, cols, rows, spacing, radius
  CameraIntrinsics truth{CameraModel::opencv5, 640, 480, {560, 560, 320, 240, -0.2, 0.05, 0, 0, 0}};
  PoseSamplingOptions poses;
  poses.count = 6;
  std::vector<ViewObservation> views;
  for (const Pose& pose : sample_board_poses(truth, grid, poses)) {
    const RenderedView view = render_grid_view(truth, pose, grid, ViewRenderOptions{});
    const GridObservation found = detect_grid(view.image, grid, GridDetectOptions{});
    if (found.found()) views.push_back({found.points_px});
  }
  CalibrationOptions options;  // opencv5 by default
  const CalibrationResult result = calibrate(views, grid, truth.width, truth.height, options);
  const double fx = result.intrinsics.params.empty() ? 0.0 : result.intrinsics.params[0];
  std::printf("%zu views, %s: fx = %.3f (true %.1f)\n", views.size(), result.message.c_str(), fx, truth.params[0]);
  return result.ok() && std::abs(fx / truth.params[0] - 1.0) < 0.01 ? 0 : 1;
}

#pragma once
// Closed-form starting values for calibrate(): Zhang's focal lengths and PnP poses, and for
// fisheye lenses a search over the equidistant focal length (fisheye_start).

#include <circlecal/calibrate.hpp>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace circlecal::calib {

// Smallest over largest singular value of the centred 2-D points: ~0 when they lie on a line.
double collinearity(const std::vector<Eigen::Vector2d>& points);

struct FocalInit {
  bool ok = false;
  std::string message;
  double fx = 0.0, fy = 0.0;
  double conditioning = 0.0;  // second over first singular value of Zhang's system
};

// Zhang's constraints h1' B h2 = 0, h1' B h1 = h2' B h2 with the principal point known
// (cx, cy) and zero skew, so B = diag(1/fx^2, 1/fy^2, 1) up to scale: three unknowns, two
// rows per homography (board x,y -> pixels). Homographies are normalised by the image
// size first. When the null space is not one-dimensional (all boards parallel to the
// image plane), the focal length is not constrained and ok is false.
FocalInit zhang_focal(const std::vector<Eigen::Matrix3d>& board_to_image, double cx, double cy, double image_scale);

// Homography from board (x, y) to pixels (cv::findHomography, all points, least squares).
bool board_homography(const std::vector<Eigen::Vector3d>& object, const std::vector<Eigen::Vector2d>& image,
                      Eigen::Matrix3d* homography);

// cam_from_board from PnP (IPPE, planar board) with the pinhole part of the camera.
bool pnp_pose(const std::vector<Eigen::Vector3d>& object, const std::vector<Eigen::Vector2d>& image, double fx,
              double fy, double cx, double cy, Pose* cam_from_board);

// Start values for the Ceres problem, principal point at (cx, cy): focal lengths and one
// cam_from_board per view, with the reprojection RMS they give through the lens model with
// its distortion at zero (what calibrate()'s stage 1 starts from).
struct StartValues {
  bool ok = false;
  std::string message;
  double fx = 0.0, fy = 0.0;
  std::vector<Pose> cam_from_board;  // per view
  double rms_px = 0.0;
};

// The pinhole path, as calibrate() takes for the OpenCV models: Zhang on the raw-pixel
// homographies, PnP on the raw pixels; rms_px through the pinhole (zero distortion) model.
// Exposed for tests: on a wide fisheye it starts far off (opencv#23962).
StartValues pinhole_start(const std::vector<Eigen::Vector3d>& object,
                          const std::vector<std::vector<Eigen::Vector2d>>& views, double cx, double cy,
                          double image_scale);

// fisheye4 start. A wide fisheye's image is not a homography of the board, so Zhang on raw
// pixels gives a meaningless focal length. Instead, for a focal length f the observed pixels
// are undistorted through the equidistant lens r = f theta (fisheye4 with k = 0, i.e.
// exactly calibrate()'s stage-1 model) to a pinhole image of focal f; Zhang on those
// homographies re-estimates f (iterated to a fixed point) and PnP gives the poses, and each
// f is scored by the RMS reprojection error of the observed pixels through the equidistant
// lens with those poses. The candidates span diagonal fields of view from 40 to 250
// degrees; the best is refined by a golden-section search on log f. ok is false only when
// no f gives every point in front of the camera with valid poses.
StartValues fisheye_start(const std::vector<Eigen::Vector3d>& object,
                          const std::vector<std::vector<Eigen::Vector2d>>& views, double cx, double cy, int width,
                          int height);

// RMS over all points of |project(board point) - observed| through the equidistant lens
// (fx, fy, cx, cy, k = 0) with the given poses; infinity when a point is behind the camera.
double equidistant_rms(const std::vector<Eigen::Vector3d>& object,
                       const std::vector<std::vector<Eigen::Vector2d>>& views, double fx, double fy, double cx,
                       double cy, const std::vector<Pose>& cam_from_board);

}  // namespace circlecal::calib

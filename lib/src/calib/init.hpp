#pragma once
// Closed-form starting values for calibrate(): Zhang's focal lengths and PnP poses.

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

}  // namespace circlecal::calib

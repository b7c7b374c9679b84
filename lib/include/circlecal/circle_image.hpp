#pragma once
// Where a circle's centre lands in the image: the bias model (docs/bias_model.md).
//
// A centre locator measures the centre of the dot's image region. Under perspective that
// region is an ellipse whose centre is not the projection of the circle's 3-D centre;
// lens distortion bends it further. predicted_circle_centre() returns what the locator
// measures: the area centroid of the region bounded by the circle's projected, distorted
// boundary. Under perspective alone the region is an ellipse and its centroid is the
// ellipse's centre; lens distortion makes it a slightly non-elliptical shape, whose
// centroid the default locator, model_centroid, measures (docs/bias_model.md).
//
// Method, exact for pinhole cameras and within ~2e-5 px with strong distortion (tests):
//  1. the circle's image in the normalised (undistorted) image plane is a conic, computed
//     in closed form from the dual conic C* = H diag(r^2, r^2, -1) H^T, H = [r1 r2 p0];
//     its centre c and shape M (ellipse {c + L u : |u| = 1}, L L^T = M) follow directly;
//  2. that ellipse is sampled at equal steps of its affine parameter, each sample is
//     distorted and mapped to pixels by the lens model;
//  3. the region's area and first moments are Green's theorem integrals over that closed
//     curve, taken with the trapezoid rule and spectral (periodic) differentiation of the
//     samples: both converge exponentially for a smooth periodic curve. With no distortion
//     the samples are an affine image of a regular polygon and the result is c exactly.

#include <circlecal/camera.hpp>

#include <Eigen/Core>
#include <optional>

namespace circlecal {

// Boundary samples used by the calibration's bias model: 2e-5 px from a dense boundary for
// 110-px dots in the corner of a k1 = -0.35 lens (tests/circle_image_test.cpp).
constexpr int kBiasModelSamples = 8;

// The double-precision form for a CameraIntrinsics: the predicted measured centre, or
// nullopt when the circle is not wholly in front of the camera.
std::optional<Eigen::Vector2d> predicted_circle_centre(const CameraIntrinsics& camera, const Pose& cam_from_board,
                                                       const Eigen::Vector2d& centre_board_m, double radius_m,
                                                       int samples = kBiasModelSamples);

}  // namespace circlecal

#pragma once
// How differently two cameras project: unprojection and a projection difference over the
// region of the image that the calibration actually observed.
//
// projection_difference(a, b, points) follows mrcal's "projection_diff" with the implied
// transformation fitted at infinity:
//   1. sample pixels q on a regular grid, (i*step, j*step) for integers i, j, keeping those
//      inside or on the convex hull of `region_points_px` (the observed dots of all used
//      views): outside it neither camera was measured, and extrapolated distortion would
//      dominate the figure;
//   2. v_a = unproject(a, q), v_b = unproject(b, q) (unit rays);
//   3. with fit_rotation, R = the rotation minimising sum |R v_a - v_b|^2 (Kabsch, SVD).
//      Two calibrations of one camera may legitimately differ by a small rotation of the
//      camera frame (a shifted principal point is almost exactly a rotation); only points
//      at infinity are used, so no translation is fitted. Without fit_rotation, R = I;
//   4. the difference at q is |project(b, R v_a) - q| in pixels of b.
// The result is the RMS and the maximum of these over the samples.

#include <circlecal/camera.hpp>

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace circlecal {

// The unit-norm camera-frame ray that `camera` projects onto pixel `px`. The distortion
// is inverted by damped Newton iterations on the normalised image point (Jacobian by
// central differences), until the reprojection of the ray is within 1e-12 px of `px` or
// stops improving; nullopt when it does not come within 1e-9 px (pixel outside the
// model's invertible range, e.g. beyond the fold of a strong radial polynomial), or
// when the solution lies where the distortion is not locally invertible.
std::optional<Eigen::Vector3d> unproject(const CameraIntrinsics& camera, const Eigen::Vector2d& px);

struct ProjectionDiffOptions {
  double grid_step_px = 16.0;  // spacing of the pixel samples
  bool fit_rotation = true;    // fit the implied rotation (see above); false: R = identity
  bool IsValid(std::string* error) const;
};

struct ProjectionDiffResult {
  double rms_px = 0.0;  // sqrt(mean |difference|^2) over the samples
  double max_px = 0.0;
  int count = 0;        // samples used; 0 when the region is degenerate (< 3 points, a line)
  Eigen::Matrix3d b_from_a = Eigen::Matrix3d::Identity();  // the fitted rotation R
};

// Samples where either camera cannot unproject, or b cannot project, are left out.
ProjectionDiffResult projection_difference(const CameraIntrinsics& a, const CameraIntrinsics& b,
                                           const std::vector<Eigen::Vector2d>& region_points_px,
                                           const ProjectionDiffOptions& options = {});

// The convex hull of `points` in order, every turn with a positive cross product
// (d1.x d2.y - d1.y d2.x > 0), without collinear points; fewer than 3 points when the
// points are degenerate (all equal or on one line).
std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> points);

// The pixels the region holds: (i*step, j*step) for integers i, j, inside or on the convex
// hull of `region_points_px` (step 1 of projection_difference above).
std::vector<Eigen::Vector2d> region_samples(const std::vector<Eigen::Vector2d>& region_points_px, double step_px);

// How uncertain the camera's projection is over the observed region: at each region sample
// q, the ray through q (unproject) is held fixed in the camera frame and the intrinsics'
// covariance (n x n, row-major, parameter order of camera_models.hpp, e.g.
// CalibrationResult::param_covariance) is propagated to the projection,
// sigma(q) = sqrt(trace(J C J^T)), J = d project / d params (central differences).
// Holding the ray fixed ignores the poses' share (mrcal also propagates the frame's
// uncertainty); the figure is therefore an upper bound of the same order.
struct ProjectionUncertainty {
  double rms_px = 0.0;  // sqrt(mean sigma^2) over the samples
  double max_px = 0.0;
  int count = 0;        // 0 when the covariance is missing or the region degenerate
};
ProjectionUncertainty projection_uncertainty(const CameraIntrinsics& camera, const std::vector<double>& covariance,
                                             const std::vector<Eigen::Vector2d>& region_points_px,
                                             double step_px = 16.0);

}  // namespace circlecal

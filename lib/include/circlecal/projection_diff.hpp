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

#include <circlecal/calibrate.hpp>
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
  std::vector<Eigen::Vector2d> samples_px;  // every region sample, in order
  std::vector<double> diff_px;              // per sample; NaN where it was left out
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

// How uncertain the camera's projection is, as mrcal defines it (mrcal 2.x
// projection_uncertainty, "mean-frames"): the observation noise (observation_sigma_px, from
// the residuals) is propagated through every optimised variable, intrinsics and board poses
// (CalibrationResult::compact_covariance). At pixel q the ray v = unproject(q) is taken at the
// range (r v; at infinity only the direction, no translation) and expressed in every board
// frame i, p_i = T_i^-1 (r v). A perturbed calibration maps these back through its perturbed
// poses and averages them, p' = mean_i T'_i p_i, then projects with its perturbed
// intrinsics: q' = project(intrinsics', p'). Averaging over the frames is what compensates
// the implied rotation of the camera frame (a shifted principal point with all the boards
// rotated the other way changes no observation, and almost no q'). With J = dq'/d[intrinsics,
// poses] (central differences), Var(q) = J C J^T, and sigma(q) = sqrt(trace(Var(q)) / 2):
// mrcal's what='rms-stdev'.
struct UncertaintyOptions {
  double range_m = 0.0;  // distance of the observed point from the camera; 0 = at infinity
  bool IsValid(std::string* error) const;
};

// The 2 x 2 covariance of q' at pixel `q`; nullopt where q does not unproject or the
// covariance is missing / of the wrong size.
std::optional<Eigen::Matrix2d> projection_covariance(const CalibrationResult& calibration, const Eigen::Vector2d& q,
                                                     const UncertaintyOptions& options = {});

struct ProjectionUncertainty {
  double rms_px = 0.0;  // sqrt(mean sigma^2) over the samples
  double max_px = 0.0;
  int count = 0;        // samples used; 0 when the covariance is missing or there are none
  std::vector<double> sigma_px;  // per sample (NaN where it could not be evaluated)
};
ProjectionUncertainty projection_uncertainty(const CalibrationResult& calibration,
                                             const std::vector<Eigen::Vector2d>& samples_px,
                                             const UncertaintyOptions& options = {});

// Every pixel (i*step, j*step) of a width x height image (for figures over the whole image).
std::vector<Eigen::Vector2d> image_samples(int width, int height, double step_px);

// The figures calibrate reports (report.json's projection_uncertainty): rms-stdev over the
// region the dots covered (the convex hull of `observed_points_px`, region_samples) and over
// the whole image (image_samples), both at `options.range_m`, sampled every `step_px`.
struct UncertaintySummary {
  double range_m = 0.0;  // 0: at infinity
  ProjectionUncertainty observed;
  ProjectionUncertainty image;
  std::vector<Eigen::Vector2d> image_samples_px;  // image.sigma_px[i] is at image_samples_px[i]
  double step_px = 16.0;
};
UncertaintySummary summarise_uncertainty(const CalibrationResult& calibration,
                                         const std::vector<Eigen::Vector2d>& observed_points_px,
                                         const UncertaintyOptions& options = {}, double step_px = 16.0);

}  // namespace circlecal

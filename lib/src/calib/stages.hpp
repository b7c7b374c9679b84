#pragma once
// The stages calibrate() and calibrate_rig() share: the residuals of a set of views, one
// Ceres solve over them, the k-sigma outlier rounds, the dense covariance from J^T J, the
// per-view figures of a CalibrationResult and its status. A view is an ObservationGroup:
// its camera's cost spec and intrinsics block, and its pose, either cam_from_board itself
// or (a rig's camera c > 0) cam_from_ref composed with ref_from_board.

#include <circlecal/calibrate.hpp>

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Sparse>
#include <array>
#include <functional>
#include <utility>
#include <set>
#include <sstream>
#include <vector>

namespace circlecal::calib {

constexpr int kMinViews = 3;

// What each residual predicts: the camera model, the aspect-ratio tie and the bias model.
struct CostSpec {
  CameraModel model = CameraModel::opencv5;
  double aspect = 0.0;       // > 0: fy = fx * aspect
  bool bias_model = false;   // predict the measured centre (circle_image.hpp), not the projected one
  double radius_m = 0.0;
  bool warp = false;         // calobject_warp: one more parameter block (2 values, metres)
  Eigen::Vector2d board_lo{0.0, 0.0}, board_hi{1.0, 1.0};  // the board's extent, for the warp's u, v
};

// The plain spec for a camera: model, fix_aspect_ratio's tie and the warp's board extent.
CostSpec plain_cost_spec(const CalibrationOptions& options, const GridSpec& grid,
                         const std::vector<Eigen::Vector3d>& object);

using Pose6 = std::array<double, 6>;  // angle-axis (rad), translation (m)
Pose pose_of(const Pose6& x);
Pose6 pose6_of(const Pose& pose);

// One view of one camera in a problem.
struct ObservationGroup {
  const CostSpec* spec = nullptr;
  double* intrinsics = nullptr;
  double* cam_from_ref = nullptr;  // nullptr: `pose` is cam_from_board
  double* pose = nullptr;          // cam_from_board, or ref_from_board when cam_from_ref is set
  const std::vector<Eigen::Vector2d>* observed = nullptr;  // per grid point
  // The residuals' weight in the solve (1 / their noise, relative): a rig's cameras with
  // different noise. Residuals are reported unweighted.
  double weight = 1.0;
};

// A problem's views and shared data. inlier[g][i]: point i of group g is a residual.
struct Observations {
  std::vector<ObservationGroup> groups;
  std::vector<std::vector<bool>> inlier;
  const std::vector<Eigen::Vector3d>* object = nullptr;
  double* warp = nullptr;  // the warp block when the specs have warp
};

// Adds the inliers' residuals (plain: the bias model off) to `problem`; returns the residual count.
int add_residuals(const Observations& obs, const CalibrationOptions& options, bool plain, ceres::Problem* problem);

// The intrinsics a camera's options hold: fixed_params and the fix_* switches.
std::set<int> held_params(const CalibrationOptions& options);

// fix_aspect_ratio in a covariance: fy (variable offset + 1) = aspect * fx (offset), so fy's
// row and column are fx's, scaled.
void tie_aspect(CompactCovariance* covariance, int offset, double aspect);

// Holds the listed parameters of an intrinsics block of n (all of them: constant).
void hold_params(double* block, int n, const std::set<int>& fixed, ceres::Problem* problem);

// Residuals (predicted - observed, px) of every point of every group at the current
// parameters; NaN where a point cannot be evaluated.
std::vector<std::vector<Eigen::Vector2d>> evaluate_residuals(const Observations& obs);

// Sum of |weight r|^2 over the inliers of obs, residuals per group.
double inlier_sum_sq(const Observations& obs, const std::vector<std::vector<Eigen::Vector2d>>& residuals);

// Adds |r|^2 (unweighted) of each inlier of group g, in point order, to *sum_sq and counts
// it in *count.
void add_group_sum_sq(const Observations& obs, size_t g, const std::vector<std::vector<Eigen::Vector2d>>& residuals,
                      double* sum_sq, int* count);

enum class Precision { start, full };

// Solver settings: tolerances by precision and model (calibrate.cpp's note), dense Schur.
ceres::Solver::Options solver_options(const CalibrationOptions& options, bool bias_model, Precision precision);

// inverse(J^T J) over `blocks` (in that column order, block_size[b] columns each) of
// `problem`, J its Jacobian; columns with (*held)[c] are left out (zero rows and columns). A
// block no residual of `problem` holds (every point on it rejected) would be a zero column:
// it is added to `problem` and its columns set in *held (left out, not eliminated), so that
// the caller's dof count can leave them out too. The blocks with eliminate[b] (poses:
// no residual holds two of them) are eliminated by their Schur complement, so the cost is
// that of the few shared parameters, not of every column; the result is in compact form
// (calibrate.hpp), of size linear in the columns: shared = S^-1, map rows the Jacobi scale
// (kept columns) and -G_e (eliminated block e, G_e = D_e^-1 B_e^T), blocks D_e^-1. Empty when
// rank-deficient (the reciprocal condition of a Jacobi-scaled pose block or of the Schur
// complement below 1e-14, as ceres's DENSE_SVD). Dense, so that the result does not depend
// on heap addresses as ceres::Covariance's elimination order does.
CompactCovariance inverse_jtj(ceres::Problem* problem, const std::vector<double*>& blocks,
                              const std::vector<int>& block_size, const std::vector<bool>& eliminate,
                              std::vector<bool>* held);

// Multiplies a covariance by `factor` (the residual variance).
void scale_covariance(CompactCovariance* covariance, double factor);

// A covariance's columns for inverse_jtj: the parameter blocks in column order, their
// sizes, which are eliminated (the board poses), which columns are held.
struct CovarianceColumns {
  std::vector<double*> blocks;
  std::vector<int> block_size;
  std::vector<bool> eliminate;
  std::vector<bool> held;
};

// The covariance of calibrate() and calibrate_rig(): inverse_jtj of the plain residuals'
// Jacobian (from a problem of obs's inliers without manifolds: every column there, held
// ones then left out), fy tied to fx (tie_aspect) at each (offset, aspect) of aspect_ties,
// scaled by the residual variance sum |weight r|^2 / dof over obs's inliers (residuals: at
// the solution; dof: residual_count minus the columns left free), its square root into
// *sigma_px. Empty (and *sigma_px untouched) when rank-deficient or without dof.
CompactCovariance scaled_inverse_jtj(const Observations& obs, const CalibrationOptions& options,
                                     const CovarianceColumns& columns,
                                     const std::vector<std::pair<int, double>>& aspect_ties, int residual_count,
                                     const std::vector<std::vector<Eigen::Vector2d>>& residuals, double* sigma_px);

// Into *result a camera's covariance over [intrinsics (n), cam_from_board per used view,
// warp (2, with `warp`)]: compact_covariance, full_covariance, the intrinsics'
// param_covariance (n x n, row-major) and param_stddev, and with `warp` the
// calobject_warp_sigma_m. Nothing for an empty covariance.
void fill_covariance_results(CompactCovariance covariance, int n, bool warp, CalibrationResult* result);

// A Sigma A^T in compact form, A sparse; the rows of A on a block's columns should be few
// (each block of the result spans them).
CompactCovariance transformed_covariance(const CompactCovariance& covariance,
                                         const Eigen::SparseMatrix<double, Eigen::RowMajor>& a);

// The dense N x N matrix of a covariance, row-major, when N is at most
// full_covariance_max_size (CalibrationResult::full_covariance); empty otherwise.
std::vector<double> full_covariance_of(const CompactCovariance& covariance);

// The k-sigma outlier rounds: solve() then, while options ask for it, reject every inlier
// whose residual coordinate exceeds max(k * RMS, outlier_min_px), and solve again (weighted
// groups: the weighted residual against k * the weighted RMS). With compute_covariance, a
// round that rejects nothing is followed by one more solve (the covariance's; the callers
// compute it after the last solve). Returns the rejected (group, point) pairs.
std::vector<PointIndex> refine_with_outlier_rounds(const CalibrationOptions& options, Observations* obs,
                                                   const std::function<ceres::Solver::Summary()>& solve);

// Per point: predicted measured centre minus projected centre (zero where either fails).
std::vector<Eigen::Vector2d> predicted_bias(const CameraIntrinsics& camera, const Pose& cam_from_board,
                                            const std::vector<Eigen::Vector3d>& object, double radius_m);

// One camera's per-view figures: view_used, cam_from_board, residuals_px (NaN where not
// observed), bias_px, view_rms_px and rms_reprojection_error_px over the inliers, and the
// projection uncertainty when compact_covariance is set. used[k] is the input view of group
// k, residuals/inlier/observed per group.
void fill_view_results(const std::vector<ViewObservation>& views, const std::vector<int>& used,
                       const std::vector<Pose>& cam_from_board, const std::vector<std::vector<Eigen::Vector2d>>& residuals,
                       const std::vector<std::vector<bool>>& inlier, const std::vector<Eigen::Vector3d>& object,
                       double radius_m, CalibrationResult* result);

// Status from the last solve's termination; writes its words ("converged", ...) to msg.
CalibrationStatus status_of(const ceres::Solver::Summary& summary, int max_iterations, std::ostringstream* msg);

}  // namespace circlecal::calib

#pragma once
// Camera calibration from ordered circle-grid observations.
//
// calibrate() initialises the intrinsics with Zhang's closed form (principal point at the
// image centre, zero skew, written out in lib/src/calib/init.cpp), each pose with PnP and
// the distortion at zero, then refines everything with Ceres (angle-axis poses, autodiff
// reprojection residuals in pixels). Parameter order: docs/conventions.md; poses are
// cam_from_board. The library prints nothing; every failure is a status with a message.

#include <algorithm>
#include <circlecal/camera.hpp>
#include <circlecal/grid.hpp>

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

namespace circlecal {

enum class RobustLoss { none, huber, cauchy };

// What the calibration predicts for each observed dot (docs/bias_model.md).
//  none:  the projection of the circle's 3-D centre (what OpenCV and most tools assume);
//  model: the centre of the image region that the circle's projected, distorted boundary
//         encloses, i.e. what the centre locators measure (perspective + distortion bias).
enum class BiasCorrection { none, model };

struct CalibrationOptions {
  CameraModel model = CameraModel::opencv5;
  // Parameter indices (camera_models.hpp order) held at their initial values.
  std::vector<int> fixed_params;
  bool fix_principal_point = false;  // cx, cy stay at the image centre ((w-1)/2, (h-1)/2)
  bool fix_aspect_ratio = false;     // fy = fx (square pixels); only fx is estimated
  bool fix_k3 = false;               // opencv5 / opencv8: k3 stays 0 (like CALIB_FIX_K3)
  RobustLoss loss = RobustLoss::none;
  double loss_scale_px = 1.0;        // Huber / Cauchy scale, pixels
  // After a solve, points whose residual norm exceeds k * (RMS residual) are dropped and the
  // problem is solved again, at most max_outlier_rounds times. 0 = off.
  double outlier_k_sigma = 0.0;
  int max_outlier_rounds = 3;
  // ... and exceeds this many pixels. The noise of a located centre is not the same for
  // every point (a small dot at the image's periphery has several times the noise of a big
  // central one), so k * RMS alone rejects the tails of the small dots on clean images;
  // below this size an error is a locator's noise, never the gross error the rounds are for.
  double outlier_min_px = 0.05;
  int max_iterations = 100;
  bool compute_covariance = true;
  // mrcal's calobject_warp: solve two parameters of board flex (reprojection_cost.hpp's
  // WarpedCost: dz = w0 (1 - u^2) + w1 (1 - v^2), u, v in [-1, 1] across the board). Config
  // grid.warp.
  bool board_warp = false;
  // The default: measured centres are modelled as measured (needs GridSpec::radius_m > 0).
  BiasCorrection bias = BiasCorrection::model;
  bool IsValid(std::string* error) const;
};

// `shared` with a lens's own keys from `lens`: model, fixed_params, fix_principal_point,
// fix_aspect_ratio, fix_k3 (a rig camera's options: the rig's solve settings, its lens's).
CalibrationOptions with_lens(const CalibrationOptions& shared, const CalibrationOptions& lens);

// One view of the grid: image points in canonical order (grid.hpp), pixels. A partial view
// (GridStatus::partial) marks the points it did not observe in `present`; their values are
// ignored (detect_grid sets them to NaN).
struct ViewObservation {
  ViewObservation(std::vector<Eigen::Vector2d> points = {}, std::vector<bool> observed_points = {})
      : points_px(std::move(points)), present(std::move(observed_points)) {}
  std::vector<Eigen::Vector2d> points_px;
  std::vector<bool> present;  // per point: observed; empty: all points observed
  bool observed(std::size_t i) const { return present.empty() || present[i]; }
};

enum class CalibrationStatus {
  converged,
  not_converged,      // the solver stopped at max_iterations; the result is the last iterate
  invalid_input,      // bad options, sizes that do not match the grid, bad image size
  too_few_views,      // fewer than 3 usable views
  degenerate_views,   // the views do not constrain the focal length (all fronto-parallel)
  collinear_points,   // object or image points on a line
  solver_failed,
};

const char* to_string(CalibrationStatus status);

struct PointIndex {
  int view = 0;
  int point = 0;
};

// A covariance over N variables in a form whose size is linear in N (the board poses of a
// calibration: none of them shares a residual with another, so their joint covariance is a
// block diagonal plus a low-rank part; calibrate.cpp's note):
//   Sigma = map * shared * map^T + sum_b (block[b] at rows and columns block_start[b]...)
// shared m x m (m: the few shared parameters, intrinsics and warp), map N x m (zero rows for
// held parameters), block[b] the b-th pose's own part. Empty when not computed.
struct CompactCovariance {
  Eigen::MatrixXd shared;
  Eigen::MatrixXd map;
  std::vector<int> block_start;
  std::vector<Eigen::MatrixXd> block;
  int size() const { return static_cast<int>(map.rows()); }
  bool empty() const { return map.rows() == 0; }
};

// left * Sigma * right^T (left k x N, right l x N), in O(N) for the compact form.
Eigen::MatrixXd covariance_product(const CompactCovariance& covariance, const Eigen::MatrixXd& left,
                                   const Eigen::MatrixXd& right);
// The count x count diagonal block of Sigma at rows and columns [first, first + count).
Eigen::MatrixXd covariance_block(const CompactCovariance& covariance, int first, int count);

// CalibrationResult::full_covariance is filled up to this many variables (2,000: 32 MB).
constexpr int full_covariance_max_size = 2000;

struct CalibrationResult {
  CalibrationStatus status = CalibrationStatus::invalid_input;
  std::string message;
  bool converged = false;
  CameraIntrinsics intrinsics;
  std::vector<double> param_stddev;          // per parameter, 0 for fixed ones; empty if not computed
  std::vector<double> param_covariance;      // n x n, row-major, same order; empty if not computed
  // The covariance of every optimised variable, N x N row-major, N = n + 6 U, in this
  // order: the n intrinsics (param_covariance is its top-left block), then, for each used
  // view in input order (view_used), its cam_from_board rotation_rad (x, y, z) and
  // translation_m (x, y, z); with options.board_warp, the 2 warp parameters last. Scaled by observation_sigma_px^2 (J^T J inverse times the
  // residual variance); zero rows/columns for held parameters. Empty when not computed, and
  // above full_covariance_max_size variables (N^2 doubles): compact_covariance holds it.
  std::vector<double> full_covariance;
  // The same covariance (same order and scaling) in compact form, whatever the view count;
  // what the projection uncertainty and the warp sigma use. Empty when not computed.
  CompactCovariance compact_covariance;
  double observation_sigma_px = 0.0;         // sqrt(sum |r|^2 / (residuals - free parameters))
  // With options.board_warp: the two warp parameters (metres, board z at the centre of each
  // parabola) and their sigma; they are the last 2 rows/columns of the covariance. Empty otherwise.
  std::vector<double> calobject_warp_m;
  std::vector<double> calobject_warp_sigma_m;
  // The projection's uncertainty at infinity over the observed region (the hull of the
  // inlier points), mrcal's rms-stdev: projection_diff.hpp's projection_uncertainty. px.
  double projection_sigma_rms_px = 0.0;
  double projection_sigma_max_px = 0.0;
  std::vector<Pose> cam_from_board;          // per input view (zero pose for unusable views)
  std::vector<bool> view_used;
  // Whether input view v was used (false past view_used's end), and how many were.
  bool used(std::size_t v) const { return v < view_used.size() && view_used[v]; }
  int views_used() const { return static_cast<int>(std::count(view_used.begin(), view_used.end(), true)); }
  double rms_reprojection_error_px = 0.0;    // sqrt(mean |r|^2) over inlier points (OpenCV's RMS)
  std::vector<double> view_rms_px;
  std::vector<std::vector<Eigen::Vector2d>> residuals_px;  // projected - observed, per view, per point; NaN where not observed
  // Per view, per point: the bias model's predicted measured centre minus the projected
  // 3-D centre, px, at the solution (computed whatever options.bias is; empty for unused views).
  std::vector<std::vector<Eigen::Vector2d>> bias_px;
  std::vector<PointIndex> outliers;          // rejected points
  std::string solver_summary;
  int iterations = 0;
  bool ok() const { return status == CalibrationStatus::converged; }
};

// Calibrates `options.model` from views of `grid` seen in width x height images.
CalibrationResult calibrate(const std::vector<ViewObservation>& views, const GridSpec& grid,
                            int width, int height, const CalibrationOptions& options);

}  // namespace circlecal

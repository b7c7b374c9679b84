// calibrate() in its stages: prepare the views, the closed-form start (calib/init.*), the
// starting solves, the refinement with outlier rounds and covariance (calib/stages.*), the
// result.

#include <circlecal/calibrate.hpp>

#include "calib/init.hpp"
#include "calib/stages.hpp"

#include <ceres/ceres.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <sstream>

namespace circlecal {

const char* to_string(CalibrationStatus status) {
  switch (status) {
    case CalibrationStatus::converged: return "converged";
    case CalibrationStatus::not_converged: return "not_converged";
    case CalibrationStatus::invalid_input: return "invalid_input";
    case CalibrationStatus::too_few_views: return "too_few_views";
    case CalibrationStatus::degenerate_views: return "degenerate_views";
    case CalibrationStatus::collinear_points: return "collinear_points";
    case CalibrationStatus::solver_failed: return "solver_failed";
  }
  return "unknown";
}

bool CalibrationOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  const int n = num_params(model);
  for (int i : fixed_params)
    if (i < 0 || i >= n) return fail("fixed parameter index " + std::to_string(i) + " outside 0.." + std::to_string(n - 1));
  if (fix_k3 && lens_model_info(model).fix_k3_param < 0)
    return fail(std::string("fix_k3 needs a model with OpenCV's radial k3 (opencv5, opencv8), not ") + to_string(model));
  if (!(loss_scale_px > 0.0) || !std::isfinite(loss_scale_px)) return fail("loss_scale_px must be positive");
  if (!(outlier_k_sigma >= 0.0) || !std::isfinite(outlier_k_sigma)) return fail("outlier_k_sigma must be >= 0");
  if (outlier_k_sigma > 0.0 && outlier_k_sigma < 1.0) return fail("outlier_k_sigma below 1 would reject most points");
  if (max_outlier_rounds < 0) return fail("max_outlier_rounds must be >= 0");
  if (!(outlier_min_px >= 0.0) || !std::isfinite(outlier_min_px)) return fail("outlier_min_px must be >= 0");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  return true;
}

CalibrationOptions with_lens(const CalibrationOptions& shared, const CalibrationOptions& lens) {
  CalibrationOptions o = shared;
  o.model = lens.model;
  o.fixed_params = lens.fixed_params;
  o.fix_principal_point = lens.fix_principal_point;
  o.fix_aspect_ratio = lens.fix_aspect_ratio;
  o.fix_k3 = lens.fix_k3;
  return o;
}

namespace {

constexpr double kMinCollinearity = 1e-3;  // minor/major spread of points below which they form a line
using calib::kMinViews;

// The parameters of calibrate()'s problem.
struct Problem {
  std::vector<double> intrinsics;
  std::vector<calib::Pose6> poses;       // per used view: cam_from_board
  std::array<double, 2> warp{0.0, 0.0};  // calobject_warp (CostSpec::warp), metres
};

// The views of a problem over `obs` (per used view) with `spec`.
calib::Observations observations_of(const calib::CostSpec& spec, Problem* p,
                                    const std::vector<std::vector<Eigen::Vector2d>>& obs,
                                    const std::vector<std::vector<bool>>& inlier,
                                    const std::vector<Eigen::Vector3d>& object) {
  calib::Observations o;
  for (size_t v = 0; v < obs.size(); ++v) o.groups.push_back({&spec, p->intrinsics.data(), nullptr, p->poses[v].data(), &obs[v]});
  o.inlier = inlier;
  o.object = &object;
  o.warp = p->warp.data();
  return o;
}

struct SolveOutput {
  ceres::Solver::Summary summary;
  int residual_count = 0;
};

// One Ceres solve over the inliers with the given parameters held constant.
SolveOutput solve(const calib::Observations& o, Problem* p, const std::set<int>& fixed,
                  const CalibrationOptions& options, calib::Precision precision = calib::Precision::full) {
  const calib::CostSpec& spec = *o.groups.front().spec;
  ceres::Problem problem;
  const int n = static_cast<int>(p->intrinsics.size());
  SolveOutput out;
  out.residual_count = calib::add_residuals(o, options, false, &problem);
  calib::hold_params(p->intrinsics.data(), n, fixed, &problem);
  ceres::Solve(calib::solver_options(options, spec.bias_model, precision), &problem, &out.summary);
  return out;
}

// The covariance over [intrinsics, poses, warp] (CalibrationResult::compact_covariance) at
// the solution, `residuals` there; its residual sigma into *sigma_px.
CompactCovariance covariance(const calib::Observations& o, Problem* p, const std::set<int>& fixed,
                             const CalibrationOptions& options, int residual_count,
                             const std::vector<std::vector<Eigen::Vector2d>>& residuals, double* sigma_px) {
  const calib::CostSpec& spec = *o.groups.front().spec;
  const int n = static_cast<int>(p->intrinsics.size());
  calib::CovarianceColumns columns;
  columns.blocks = {p->intrinsics.data()};
  columns.block_size = {n};
  for (auto& pose : p->poses) columns.blocks.push_back(pose.data()), columns.block_size.push_back(6);
  if (spec.warp) columns.blocks.push_back(p->warp.data()), columns.block_size.push_back(2);
  const int total = n + 6 * static_cast<int>(p->poses.size()) + (spec.warp ? 2 : 0);
  columns.held.assign(total, false);
  for (int i : fixed) columns.held[i] = true;
  columns.eliminate.assign(columns.blocks.size(), true);  // the poses
  columns.eliminate.front() = false;                        // the intrinsics
  if (spec.warp) columns.eliminate.back() = false;          // the warp
  std::vector<std::pair<int, double>> aspect_ties;
  if (spec.aspect > 0.0) aspect_ties.emplace_back(0, spec.aspect);
  return calib::scaled_inverse_jtj(o, options, columns, aspect_ties, residual_count, residuals, sigma_px);
}

// Stage 1, prepare the views: the options, grid and size checked; the usable views (right
// size, finite, not on a line; a partial view counts by its observed points) listed.
struct PreparedViews {
  std::vector<Eigen::Vector3d> object;
  std::vector<int> used;                          // input index of each usable view
  std::vector<std::vector<Eigen::Vector2d>> obs;  // per used view, every point
  std::vector<std::vector<bool>> inlier;          // per used view: observed (points a partial view lacks are never inliers)
  std::vector<Eigen::Vector3d> observed_object(size_t k) const {
    std::vector<Eigen::Vector3d> o;
    for (size_t i = 0; i < object.size(); ++i)
      if (inlier[k][i]) o.push_back(object[i]);
    return o;
  }
  std::vector<Eigen::Vector2d> observed_image(size_t k) const {
    std::vector<Eigen::Vector2d> o;
    for (size_t i = 0; i < object.size(); ++i)
      if (inlier[k][i]) o.push_back(obs[k][i]);
    return o;
  }
  bool complete(size_t k) const { return observed_image(k).size() == object.size(); }
};

// false, with result's status and message set: a stage's failure.
bool failed(CalibrationStatus status, const std::string& message, CalibrationResult* result) {
  result->status = status;
  result->message = message;
  return false;
}

// false with result's status and message set.
bool prepare_views(const std::vector<ViewObservation>& views, const GridSpec& grid, int width, int height,
                   const CalibrationOptions& options, PreparedViews* pv, CalibrationResult* result) {
  auto fail = [&](CalibrationStatus s, const std::string& m) { return failed(s, m, result); };
  std::string error;
  if (!options.IsValid(&error)) return fail(CalibrationStatus::invalid_input, "invalid options: " + error);
  if (!grid.IsValid(&error)) return fail(CalibrationStatus::invalid_input, "invalid grid: " + error);
  if (width <= 0 || height <= 0) return fail(CalibrationStatus::invalid_input, "image size must be positive");
  if (options.bias == BiasCorrection::model && !(grid.radius_m > 0.0))
    return fail(CalibrationStatus::invalid_input, "the bias model needs the grid's dot radius (radius_m > 0)");
  pv->object = grid_object_points(grid);
  {
    std::vector<Eigen::Vector2d> xy;
    for (const auto& p : pv->object) xy.emplace_back(p.x(), p.y());
    if (calib::collinearity(xy) < kMinCollinearity)
      return fail(CalibrationStatus::collinear_points, "the grid's object points lie on a line");
  }
  int collinear_views = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    const auto& pts = views[v].points_px;
    if (static_cast<int>(pts.size()) != grid.num_points())
      return fail(CalibrationStatus::invalid_input, "view " + std::to_string(v) + " has " + std::to_string(pts.size()) +
                                                        " points, the grid " + std::to_string(grid.num_points()));
    if (!views[v].present.empty() && views[v].present.size() != pts.size())
      return fail(CalibrationStatus::invalid_input, "view " + std::to_string(v) + " has " +
                                                        std::to_string(views[v].present.size()) + " presence flags for " +
                                                        std::to_string(pts.size()) + " points");
    bool finite = true;
    for (size_t i = 0; i < pts.size(); ++i) finite = finite && (!views[v].observed(i) || pts[i].allFinite());
    if (!finite) return fail(CalibrationStatus::invalid_input, "view " + std::to_string(v) + " has non-finite points");
    std::vector<bool> observed(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) observed[i] = views[v].observed(i);
    pv->obs.push_back(pts);
    pv->inlier.push_back(observed);
    const std::vector<Eigen::Vector2d> seen = pv->observed_image(pv->obs.size() - 1);
    if (seen.size() < 6 || calib::collinearity(seen) < kMinCollinearity) {
      ++collinear_views;
      pv->obs.pop_back();
      pv->inlier.pop_back();
      continue;
    }
    pv->used.push_back(static_cast<int>(v));
  }
  if (static_cast<int>(pv->used.size()) < kMinViews) {
    std::string m = std::to_string(pv->used.size()) + " usable views, calibration needs at least " + std::to_string(kMinViews);
    if (collinear_views > 0) {
      return fail(CalibrationStatus::collinear_points,
                  m + " (" + std::to_string(collinear_views) + " views have their image points on a line)");
    }
    return fail(CalibrationStatus::too_few_views, m);
  }
  return true;
}

// Stage 2, the closed-form start: Zhang with the principal point at the image centre and
// PnP poses, distortion zero. Zhang on raw pixels fails for wide fisheye lenses
// (opencv#23962), so fisheye4 takes its focal length and poses from a search over the
// equidistant focal length (calib::fisheye_start, calib/init.cpp).
bool start_values(const PreparedViews& pv, int width, int height, const CalibrationOptions& options, Problem* p,
                  CalibrationResult* result) {
  auto fail = [&](CalibrationStatus s, const std::string& m) { return failed(s, m, result); };
  const std::vector<int>& used = pv.used;
  const double cx0 = 0.5 * (width - 1), cy0 = 0.5 * (height - 1);
  std::vector<Eigen::Matrix3d> homographies;
  for (size_t k = 0; k < used.size(); ++k) {
    Eigen::Matrix3d h;
    if (!calib::board_homography(pv.observed_object(k), pv.observed_image(k), &h))
      return fail(CalibrationStatus::solver_failed, "no homography for view " + std::to_string(used[k]));
    homographies.push_back(h);
  }
  calib::FocalInit focal;
  std::vector<Pose> start_poses;
  if (options.model == CameraModel::fisheye4) {
    // The start's search scores whole views: it runs on the complete ones; a partial view's
    // pose is PnP on its points undistorted through the equidistant lens found.
    std::vector<std::vector<Eigen::Vector2d>> complete;
    for (size_t k = 0; k < used.size(); ++k)
      if (pv.complete(k)) complete.push_back(pv.obs[k]);
    if (static_cast<int>(complete.size()) < kMinViews)
      return fail(CalibrationStatus::too_few_views,
                  "the fisheye4 start needs " + std::to_string(kMinViews) + " complete views, got " +
                      std::to_string(complete.size()) + " (and " + std::to_string(used.size() - complete.size()) +
                      " partial ones)");
    const calib::StartValues start = calib::fisheye_start(pv.object, complete, cx0, cy0, width, height);
    if (!start.ok) return fail(CalibrationStatus::degenerate_views, start.message);
    focal.ok = true;
    focal.fx = start.fx;
    focal.fy = start.fy;
    std::size_t next_complete = 0;
    for (size_t k = 0; k < used.size(); ++k) {
      if (pv.complete(k)) {
        start_poses.push_back(start.cam_from_board[next_complete++]);
        continue;
      }
      std::vector<Eigen::Vector2d> normalised;
      for (const Eigen::Vector2d& q : pv.observed_image(k)) {
        const Eigen::Vector2d d((q.x() - cx0) / start.fx, (q.y() - cy0) / start.fy);
        const double theta = d.norm();
        if (!(theta < 1.5)) return fail(CalibrationStatus::solver_failed, "no start pose for view " + std::to_string(used[k]));
        normalised.push_back(theta > 0.0 ? Eigen::Vector2d(d * std::tan(theta) / theta) : d);
      }
      Pose pose;
      if (!calib::pnp_pose(pv.observed_object(k), normalised, 1.0, 1.0, 0.0, 0.0, &pose))
        return fail(CalibrationStatus::solver_failed, "PnP failed for view " + std::to_string(used[k]));
      start_poses.push_back(pose);
    }
  } else {
    focal = calib::zhang_focal(homographies, cx0, cy0, std::max(width, height));
    if (!focal.ok) return fail(CalibrationStatus::degenerate_views, focal.message);
  }
  const double f_mean = 0.5 * (focal.fx + focal.fy);
  p->intrinsics.assign(num_params(options.model), 0.0);
  p->intrinsics[0] = options.fix_aspect_ratio ? f_mean : focal.fx;
  p->intrinsics[1] = options.fix_aspect_ratio ? f_mean : focal.fy;
  p->intrinsics[2] = cx0;
  p->intrinsics[3] = cy0;
  for (size_t k = 0; k < used.size(); ++k) {
    Pose pose;
    if (!start_poses.empty()) {
      pose = start_poses[k];
    } else if (!calib::pnp_pose(pv.observed_object(k), pv.observed_image(k), p->intrinsics[0], p->intrinsics[1], cx0,
                                cy0, &pose)) {
      return fail(CalibrationStatus::solver_failed, "PnP failed for view " + std::to_string(used[k]));
    }
    p->poses.push_back(calib::pose6_of(pose));
  }
  return true;
}

// Stage 3, the starting solves. The first holds the distortion at zero, so that a strongly
// distorting lens (fisheye) first gets a sensible focal length and poses. With the bias
// model, cheap plain solves on bias-shifted observations follow: they leave the expensive
// model only the last few iterations.
void starting_solves(const PreparedViews& pv, const calib::CostSpec& plain, const std::set<int>& fixed, int width,
                     int height, const CalibrationOptions& options, Problem* p) {
  const int n = num_params(options.model);
  if (n > 4) {
    std::set<int> stage1 = fixed;
    for (int i = 4; i < n; ++i) stage1.insert(i);
    solve(observations_of(plain, p, pv.obs, pv.inlier, pv.object), p, stage1, options, calib::Precision::start);
  }
  if (options.bias != BiasCorrection::model) return;
  // Fixed-point start for the bias model: solve the cheap problem with the observations
  // shifted by the bias predicted at the current estimate, twice (from the stage-1
  // estimate, then from that solution). The autodiff solve through the model then starts
  // within a few thousandths of a pixel of its optimum.
  for (int round = 0; round < 2; ++round) {
    CameraIntrinsics current{options.model, width, height, p->intrinsics};
    if (plain.aspect > 0.0) current.params[1] = current.params[0] * plain.aspect;
    std::vector<std::vector<Eigen::Vector2d>> shifted = pv.obs;
    for (size_t v = 0; v < pv.obs.size(); ++v) {
      const std::vector<Eigen::Vector2d> bias =
          calib::predicted_bias(current, calib::pose_of(p->poses[v]), pv.object, plain.radius_m);
      for (size_t i = 0; i < pv.object.size(); ++i) shifted[v][i] -= bias[i];
    }
    solve(observations_of(plain, p, shifted, pv.inlier, pv.object), p, fixed, options, calib::Precision::start);
  }
}

}  // namespace

CalibrationResult calibrate(const std::vector<ViewObservation>& views, const GridSpec& grid, int width, int height,
                            const CalibrationOptions& options) {
  CalibrationResult result;
  result.intrinsics.model = options.model;
  result.intrinsics.width = width;
  result.intrinsics.height = height;
  result.cam_from_board.assign(views.size(), Pose{});
  result.view_used.assign(views.size(), false);
  PreparedViews pv;
  if (!prepare_views(views, grid, width, height, options, &pv, &result)) return result;
  Problem p;
  if (!start_values(pv, width, height, options, &p, &result)) return result;
  const std::set<int> fixed = calib::held_params(options);
  const calib::CostSpec plain = calib::plain_cost_spec(options, grid, pv.object);
  starting_solves(pv, plain, fixed, width, height, options, &p);

  // Stage 4, refine with the outlier rounds.
  calib::CostSpec spec = plain;
  spec.bias_model = options.bias == BiasCorrection::model;
  calib::Observations o = observations_of(spec, &p, pv.obs, pv.inlier, pv.object);
  SolveOutput out;
  const std::vector<PointIndex> rejected = calib::refine_with_outlier_rounds(options, &o, [&] {
    out = solve(o, &p, fixed, options);
    return out.summary;
  });
  for (const PointIndex& r : rejected) result.outliers.push_back({pv.used[r.view], r.point});

  // Stage 5, the result: the residuals and the covariance at the last solve's parameters.
  const int n = num_params(options.model);
  const std::vector<std::vector<Eigen::Vector2d>> residuals = calib::evaluate_residuals(o);
  if (options.compute_covariance)
    calib::fill_covariance_results(
        covariance(o, &p, fixed, options, out.residual_count, residuals, &result.observation_sigma_px), n,
        options.board_warp, &result);
  if (spec.aspect > 0.0) p.intrinsics[1] = p.intrinsics[0] * spec.aspect;
  result.intrinsics.params = p.intrinsics;
  if (options.board_warp) result.calobject_warp_m = {p.warp[0], p.warp[1]};
  result.solver_summary = out.summary.BriefReport();
  result.iterations = static_cast<int>(out.summary.iterations.size());
  std::vector<Pose> poses;
  for (const calib::Pose6& x : p.poses) poses.push_back(calib::pose_of(x));
  calib::fill_view_results(views, pv.used, poses, residuals, o.inlier, pv.object, grid.radius_m, &result);
  std::ostringstream msg;
  result.status = calib::status_of(out.summary, options.max_iterations, &msg);
  result.converged = result.status == CalibrationStatus::converged;
  msg << "; " << pv.used.size() << " of " << views.size() << " views, RMS " << result.rms_reprojection_error_px
      << " px, " << result.outliers.size() << " outliers";
  if (options.compute_covariance && result.compact_covariance.empty()) msg << "; covariance unavailable (rank-deficient)";
  result.message = msg.str();
  return result;
}

}  // namespace circlecal

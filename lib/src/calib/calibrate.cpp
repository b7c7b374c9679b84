// calibrate(): validation, closed-form start (calib/init.*), Ceres refinement with
// outlier rounds, covariance.

#include <circlecal/calibrate.hpp>

#include <circlecal/circle_image.hpp>
#include <circlecal/projection_diff.hpp>

#include "calib/init.hpp"
#include "calib/reprojection_cost.hpp"

#include <ceres/ceres.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <limits>
#include <cmath>
#include <memory>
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
  if (fix_k3 && model != CameraModel::opencv5 && model != CameraModel::opencv8)
    return fail("fix_k3 needs the opencv5 or opencv8 model");
  if (!(loss_scale_px > 0.0) || !std::isfinite(loss_scale_px)) return fail("loss_scale_px must be positive");
  if (!(outlier_k_sigma >= 0.0) || !std::isfinite(outlier_k_sigma)) return fail("outlier_k_sigma must be >= 0");
  if (outlier_k_sigma > 0.0 && outlier_k_sigma < 1.0) return fail("outlier_k_sigma below 1 would reject most points");
  if (max_outlier_rounds < 0) return fail("max_outlier_rounds must be >= 0");
  if (!(outlier_min_px >= 0.0) || !std::isfinite(outlier_min_px)) return fail("outlier_min_px must be >= 0");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  return true;
}

namespace {

constexpr double kMinCollinearity = 1e-3;  // minor/major spread of points below which they form a line
constexpr int kMinViews = 3;

struct Problem {
  std::vector<double> intrinsics;
  std::vector<std::array<double, 6>> poses;  // per used view: angle-axis, translation
  std::array<double, 2> warp{0.0, 0.0};      // calobject_warp (CostSpec::warp), metres
};

ceres::LossFunction* make_loss(const CalibrationOptions& o) {
  switch (o.loss) {
    case RobustLoss::none: return nullptr;
    case RobustLoss::huber: return new ceres::HuberLoss(o.loss_scale_px);
    case RobustLoss::cauchy: return new ceres::CauchyLoss(o.loss_scale_px);
  }
  return nullptr;
}

// What each residual predicts: the camera model, the aspect-ratio tie and the bias model.
struct CostSpec {
  CameraModel model = CameraModel::opencv5;
  double aspect = 0.0;       // > 0: fy = fx * aspect
  bool bias_model = false;   // predict the measured centre (circle_image.hpp), not the projected one
  double radius_m = 0.0;
  bool warp = false;                  // calobject_warp: a third parameter block (Problem::warp)
  Eigen::Vector2d board_lo{0.0, 0.0}, board_hi{1.0, 1.0};  // the board's extent, for the warp's u, v
};

ceres::CostFunction* make_cost(const CostSpec& spec, const Eigen::Vector2d& observed, const Eigen::Vector3d& object) {
  return calib::with_model(spec.model, [&](auto m) -> ceres::CostFunction* {
    using Model = decltype(m);
    if (spec.warp) {
      const Eigen::Vector2d span = (spec.board_hi - spec.board_lo).cwiseMax(1e-12);
      const double u = 2.0 * (object.x() - spec.board_lo.x()) / span.x() - 1.0;
      const double v = 2.0 * (object.y() - spec.board_lo.y()) / span.y() - 1.0;
      if (spec.bias_model) {
        using Cost = calib::WarpedCost<calib::CircleCentreCost<Model>>;
        return new ceres::AutoDiffCostFunction<Cost, 2, Cost::kNumParams, 6, 2>(new Cost(
            new calib::CircleCentreCost<Model>(observed, object, spec.radius_m, spec.aspect, kBiasModelSamples), u, v));
      }
      using Cost = calib::WarpedCost<calib::ReprojectionCost<Model>>;
      return new ceres::AutoDiffCostFunction<Cost, 2, Cost::kNumParams, 6, 2>(
          new Cost(new calib::ReprojectionCost<Model>(observed, object, spec.aspect), u, v));
    }
    if (spec.bias_model) {
      using Cost = calib::CircleCentreCost<Model>;
      return new ceres::AutoDiffCostFunction<Cost, 2, Cost::kNumParams, 6>(
          new Cost(observed, object, spec.radius_m, spec.aspect, kBiasModelSamples));
    }
    using Cost = calib::ReprojectionCost<Model>;
    return new ceres::AutoDiffCostFunction<Cost, 2, Cost::kNumParams, 6>(new Cost(observed, object, spec.aspect));
  });
}

struct Residuals {
  std::vector<std::vector<Eigen::Vector2d>> per_point;  // per used view
  bool ok = true;
};

Residuals compute_residuals(const CostSpec& spec, const Problem& p, const std::vector<std::vector<Eigen::Vector2d>>& obs,
                            const std::vector<Eigen::Vector3d>& object) {
  Residuals r;
  r.per_point.resize(obs.size());
  for (size_t v = 0; v < obs.size(); ++v) {
    for (size_t i = 0; i < object.size(); ++i) {
      std::unique_ptr<ceres::CostFunction> cost(make_cost(spec, obs[v][i], object[i]));
      const double* blocks[3] = {p.intrinsics.data(), p.poses[v].data(), p.warp.data()};
      double res[2] = {0.0, 0.0};
      if (!cost->Evaluate(blocks, res, nullptr)) {
        r.ok = false;
        res[0] = res[1] = std::numeric_limits<double>::quiet_NaN();
      }
      r.per_point[v].emplace_back(res[0], res[1]);
    }
  }
  return r;
}

struct SolveOutput {
  ceres::Solver::Summary summary;
  std::vector<double> stddev;
  std::vector<double> covariance;  // n x n row-major, scaled by the residual variance; empty: none
  std::vector<double> full_covariance;  // [intrinsics, poses], same scaling (CalibrationResult)
  double observation_sigma_px = 0.0;    // sqrt(sum r^2 / dof)
};

enum class Precision { start, full };

// The residuals of the inliers and the held parameters, on `problem`; returns the residual count.
int build_problem(const CostSpec& spec, Problem* p, const std::vector<std::vector<Eigen::Vector2d>>& obs,
                  const std::vector<std::vector<bool>>& inlier, const std::vector<Eigen::Vector3d>& object,
                  const std::set<int>& fixed, const CalibrationOptions& options, ceres::Problem* problem) {
  const int n = static_cast<int>(p->intrinsics.size());
  int residual_count = 0;
  for (size_t v = 0; v < obs.size(); ++v) {
    for (size_t i = 0; i < object.size(); ++i) {
      if (!inlier[v][i]) continue;
      if (spec.warp)
        problem->AddResidualBlock(make_cost(spec, obs[v][i], object[i]), make_loss(options), p->intrinsics.data(),
                                  p->poses[v].data(), p->warp.data());
      else
        problem->AddResidualBlock(make_cost(spec, obs[v][i], object[i]), make_loss(options), p->intrinsics.data(),
                                  p->poses[v].data());
      residual_count += 2;
    }
  }
  if (static_cast<int>(fixed.size()) >= n) {
    problem->SetParameterBlockConstant(p->intrinsics.data());
  } else if (!fixed.empty()) {
    problem->SetManifold(p->intrinsics.data(), new ceres::SubsetManifold(n, std::vector<int>(fixed.begin(), fixed.end())));
  }
  return residual_count;
}

// One Ceres solve over the inliers with the given parameters held constant; with
// `covariance`, the parameters' standard deviations at the solution.
SolveOutput solve(const CostSpec& spec, Problem* p, const std::vector<std::vector<Eigen::Vector2d>>& obs,
                  const std::vector<std::vector<bool>>& inlier, const std::vector<Eigen::Vector3d>& object,
                  const std::set<int>& fixed, const CalibrationOptions& options, bool covariance,
                  Precision precision = Precision::full) {
  ceres::Problem problem;
  const int n = static_cast<int>(p->intrinsics.size());
  const int residual_count = build_problem(spec, p, obs, inlier, object, fixed, options, &problem);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = options.max_iterations;
  // The plain problem is solved to the last digits (it is cross-checked against OpenCV to
  // sigma/10). The bias model starts at the fixed point of the cheap problem, within a few
  // thousandths of a pixel: 1e-9 relative steps (1e-6 px on fx ~ 1000) end it. A starting
  // stage (distortion held at zero, or the bias model's fixed-point rounds) only needs to
  // land near the solution.
  const double tol = precision == Precision::start ? 1e-8 : spec.bias_model ? 1e-9 : 1e-14;
  so.function_tolerance = tol;
  so.gradient_tolerance = 1e-2 * tol;
  so.parameter_tolerance = tol;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  SolveOutput out;
  ceres::Solve(so, &problem, &out.summary);
  if (!covariance) return out;

  // The covariance over [intrinsics, poses, warp] (CalibrationResult::full_covariance):
  // inverse(J^T J) over the free parameters, J the (loss-weighted) Jacobian in that column
  // order, from a copy of the problem without manifolds (every column there; held ones are
  // then left out). Computed here, densely, rather than by ceres::Covariance, whose
  // elimination order over many blocks follows their heap addresses: its last bits changed
  // from run to run. Rank deficiency (reciprocal condition of the Jacobi-scaled J^T J below
  // 1e-14, as ceres's DENSE_SVD) means no covariance. With the bias model, the plain
  // residuals' Jacobian at the same parameters: the bias changes it by ~1e-4 of itself (its
  // derivatives are the bias's, a fraction of a pixel, against the projection's), which
  // leaves sigma the same to ~1e-4, for a third of the cost.
  CostSpec jacobian_spec = spec;
  jacobian_spec.bias_model = false;
  ceres::Problem jacobian_problem;
  build_problem(jacobian_spec, p, obs, inlier, object, {}, options, &jacobian_problem);
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = {p->intrinsics.data()};
  for (auto& pose : p->poses) eo.parameter_blocks.push_back(pose.data());
  if (spec.warp) eo.parameter_blocks.push_back(p->warp.data());
  eo.num_threads = 1;
  const int total = n + 6 * static_cast<int>(p->poses.size()) + (spec.warp ? 2 : 0);
  ceres::CRSMatrix jac;
  if (!jacobian_problem.Evaluate(eo, nullptr, nullptr, nullptr, &jac) || jac.num_cols != total) return out;
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(total, total);
  for (int row = 0; row < jac.num_rows; ++row)
    for (int a = jac.rows[row]; a < jac.rows[row + 1]; ++a)
      for (int b = jac.rows[row]; b < jac.rows[row + 1]; ++b)
        jtj(jac.cols[a], jac.cols[b]) += jac.values[a] * jac.values[b];
  std::vector<int> free_index;
  for (int i = 0; i < total; ++i)
    if (i >= n || !fixed.count(i)) free_index.push_back(i);
  const int m = static_cast<int>(free_index.size());
  Eigen::MatrixXd a(m, m);
  Eigen::VectorXd scale(m);
  for (int i = 0; i < m; ++i) scale[i] = jtj(free_index[i], free_index[i]) > 0.0 ? 1.0 / std::sqrt(jtj(free_index[i], free_index[i])) : 0.0;
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < m; ++k) a(i, k) = jtj(free_index[i], free_index[k]) * scale[i] * scale[k];
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(a);
  if (eig.info() != Eigen::Success || m == 0) return out;
  const Eigen::VectorXd lambda = eig.eigenvalues();
  if (!(lambda.minCoeff() > 1e-14 * lambda.maxCoeff())) return out;
  const Eigen::MatrixXd inv = eig.eigenvectors() * lambda.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  std::vector<double> full(static_cast<size_t>(total) * total, 0.0);
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < m; ++k)
      full[static_cast<size_t>(free_index[i]) * total + free_index[k]] = inv(i, k) * scale[i] * scale[k];
  // Ceres' covariance assumes unit residual variance; scale by the estimated one (raw
  // residuals, also under a robust loss).
  const int free_params = (n - static_cast<int>(std::min<size_t>(fixed.size(), n))) + 6 * static_cast<int>(obs.size()) +
                          (spec.warp ? 2 : 0);
  const int dof = residual_count - free_params;
  if (dof <= 0) return out;
  double sum_sq = 0.0;
  const Residuals r = compute_residuals(spec, *p, obs, object);
  for (size_t v = 0; v < obs.size(); ++v)
    for (size_t i = 0; i < object.size(); ++i)
      if (inlier[v][i]) sum_sq += r.per_point[v][i].squaredNorm();
  const double variance = sum_sq / dof;
  out.observation_sigma_px = std::sqrt(variance);
  // fy = aspect * fx under fix_aspect_ratio: fy's row and column are fx's, scaled.
  if (spec.aspect > 0.0)
    for (int i = 0; i < total; ++i) {
      full[static_cast<size_t>(1) * total + i] = spec.aspect * full[static_cast<size_t>(0) * total + i];
      full[static_cast<size_t>(i) * total + 1] = spec.aspect * full[static_cast<size_t>(i) * total + 0];
    }
  out.full_covariance.resize(full.size());
  for (size_t i = 0; i < full.size(); ++i) out.full_covariance[i] = full[i] * variance;
  out.covariance.resize(static_cast<size_t>(n) * n);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < n; ++k) out.covariance[i * n + k] = out.full_covariance[static_cast<size_t>(i) * total + k];
  out.stddev.resize(n);
  for (int i = 0; i < n; ++i) out.stddev[i] = std::sqrt(std::max(0.0, out.covariance[i * n + i]));
  return out;
}

Pose pose_of(const std::array<double, 6>& x) {
  Pose pose;
  pose.rotation_rad = Eigen::Vector3d(x[0], x[1], x[2]);
  pose.translation_m = Eigen::Vector3d(x[3], x[4], x[5]);
  return pose;
}

// Per point: predicted measured centre minus projected centre (zero where either fails).
std::vector<Eigen::Vector2d> predicted_bias(const CameraIntrinsics& camera, const Pose& cam_from_board,
                                            const std::vector<Eigen::Vector3d>& object, double radius_m) {
  std::vector<Eigen::Vector2d> bias(object.size(), Eigen::Vector2d::Zero());
  if (!(radius_m > 0.0)) return bias;
  for (size_t i = 0; i < object.size(); ++i) {
    const auto measured = predicted_circle_centre(camera, cam_from_board, object[i].head<2>(), radius_m);
    const auto projected = project(camera, transform(cam_from_board, object[i]));
    if (measured && projected) bias[i] = *measured - *projected;
  }
  return bias;
}

}  // namespace

CalibrationResult calibrate(const std::vector<ViewObservation>& views, const GridSpec& grid, int width, int height,
                            const CalibrationOptions& options) {
  CalibrationResult result;
  result.intrinsics.model = options.model;
  result.intrinsics.width = width;
  result.intrinsics.height = height;
  auto fail = [&](CalibrationStatus s, const std::string& m) {
    result.status = s;
    result.message = m;
    return result;
  };
  std::string error;
  if (!options.IsValid(&error)) return fail(CalibrationStatus::invalid_input, "invalid options: " + error);
  if (!grid.IsValid(&error)) return fail(CalibrationStatus::invalid_input, "invalid grid: " + error);
  if (width <= 0 || height <= 0) return fail(CalibrationStatus::invalid_input, "image size must be positive");
  if (options.bias == BiasCorrection::model && !(grid.radius_m > 0.0))
    return fail(CalibrationStatus::invalid_input, "the bias model needs the grid's dot radius (radius_m > 0)");
  const std::vector<Eigen::Vector3d> object = grid_object_points(grid);
  {
    std::vector<Eigen::Vector2d> xy;
    for (const auto& p : object) xy.emplace_back(p.x(), p.y());
    if (calib::collinearity(xy) < kMinCollinearity)
      return fail(CalibrationStatus::collinear_points, "the grid's object points lie on a line");
  }
  result.cam_from_board.assign(views.size(), Pose{});
  result.view_used.assign(views.size(), false);

  // Usable views: right size, finite, not on a line. A partial view counts by its observed
  // points (ViewObservation::present): the subsets below.
  std::vector<int> used;
  int collinear_views = 0;
  auto observed_object = [&](int v) {
    std::vector<Eigen::Vector3d> o;
    for (size_t i = 0; i < object.size(); ++i)
      if (views[v].observed(i)) o.push_back(object[i]);
    return o;
  };
  auto observed_image = [&](int v) {
    std::vector<Eigen::Vector2d> o;
    for (size_t i = 0; i < object.size(); ++i)
      if (views[v].observed(i)) o.push_back(views[v].points_px[i]);
    return o;
  };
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
    const std::vector<Eigen::Vector2d> seen = observed_image(static_cast<int>(v));
    if (seen.size() < 6 || calib::collinearity(seen) < kMinCollinearity) {
      ++collinear_views;
      continue;
    }
    used.push_back(static_cast<int>(v));
  }
  if (static_cast<int>(used.size()) < kMinViews) {
    std::string m = std::to_string(used.size()) + " usable views, calibration needs at least " + std::to_string(kMinViews);
    if (collinear_views > 0) {
      return fail(CalibrationStatus::collinear_points,
                  m + " (" + std::to_string(collinear_views) + " views have their image points on a line)");
    }
    return fail(CalibrationStatus::too_few_views, m);
  }

  // Closed-form start: Zhang with the principal point at the image centre.
  const double cx0 = 0.5 * (width - 1), cy0 = 0.5 * (height - 1);
  std::vector<Eigen::Matrix3d> homographies;
  for (int v : used) {
    Eigen::Matrix3d h;
    if (!calib::board_homography(observed_object(v), observed_image(v), &h))
      return fail(CalibrationStatus::solver_failed, "no homography for view " + std::to_string(v));
    homographies.push_back(h);
  }
  // -- begin fisheye4 start (calib::fisheye_start, calib/init.cpp): Zhang on raw pixels fails
  // for wide fisheye lenses (opencv#23962), so fisheye4 takes its focal length and poses from
  // a search over the equidistant focal length; the other models take Zhang + PnP.
  std::vector<std::vector<Eigen::Vector2d>> obs;
  for (int v : used) obs.push_back(views[v].points_px);
  calib::FocalInit focal;
  std::vector<Pose> start_poses;
  if (options.model == CameraModel::fisheye4) {
    // The start's search scores whole views: it runs on the complete ones; a partial view's
    // pose is PnP on its points undistorted through the equidistant lens found.
    std::vector<std::vector<Eigen::Vector2d>> complete;
    for (size_t k = 0; k < used.size(); ++k)
      if (observed_image(used[k]).size() == object.size()) complete.push_back(obs[k]);
    if (static_cast<int>(complete.size()) < kMinViews)
      return fail(CalibrationStatus::too_few_views,
                  "the fisheye4 start needs " + std::to_string(kMinViews) + " complete views, got " +
                      std::to_string(complete.size()) + " (and " + std::to_string(used.size() - complete.size()) +
                      " partial ones)");
    const calib::StartValues start = calib::fisheye_start(object, complete, cx0, cy0, width, height);
    if (!start.ok) return fail(CalibrationStatus::degenerate_views, start.message);
    focal.ok = true;
    focal.fx = start.fx;
    focal.fy = start.fy;
    std::size_t next_complete = 0;
    for (size_t k = 0; k < used.size(); ++k) {
      if (observed_image(used[k]).size() == object.size()) {
        start_poses.push_back(start.cam_from_board[next_complete++]);
        continue;
      }
      std::vector<Eigen::Vector2d> normalised;
      for (const Eigen::Vector2d& p : observed_image(used[k])) {
        const Eigen::Vector2d d((p.x() - cx0) / start.fx, (p.y() - cy0) / start.fy);
        const double theta = d.norm();
        if (!(theta < 1.5)) return fail(CalibrationStatus::solver_failed, "no start pose for view " + std::to_string(used[k]));
        normalised.push_back(theta > 0.0 ? Eigen::Vector2d(d * std::tan(theta) / theta) : d);
      }
      Pose pose;
      if (!calib::pnp_pose(observed_object(used[k]), normalised, 1.0, 1.0, 0.0, 0.0, &pose))
        return fail(CalibrationStatus::solver_failed, "PnP failed for view " + std::to_string(used[k]));
      start_poses.push_back(pose);
    }
  } else {
    focal = calib::zhang_focal(homographies, cx0, cy0, std::max(width, height));
    if (!focal.ok) return fail(CalibrationStatus::degenerate_views, focal.message);
  }
  const double aspect = options.fix_aspect_ratio ? 1.0 : 0.0;
  const double f_mean = 0.5 * (focal.fx + focal.fy);

  Problem p;
  p.intrinsics.assign(num_params(options.model), 0.0);
  p.intrinsics[0] = options.fix_aspect_ratio ? f_mean : focal.fx;
  p.intrinsics[1] = options.fix_aspect_ratio ? f_mean : focal.fy;
  p.intrinsics[2] = cx0;
  p.intrinsics[3] = cy0;
  for (size_t k = 0; k < used.size(); ++k) {
    Pose pose;
    if (!start_poses.empty()) {
      pose = start_poses[k];
    } else if (!calib::pnp_pose(observed_object(used[k]), observed_image(used[k]), p.intrinsics[0], p.intrinsics[1],
                                cx0, cy0, &pose)) {
      return fail(CalibrationStatus::solver_failed, "PnP failed for view " + std::to_string(used[k]));
    }
    p.poses.push_back({pose.rotation_rad.x(), pose.rotation_rad.y(), pose.rotation_rad.z(), pose.translation_m.x(),
                       pose.translation_m.y(), pose.translation_m.z()});
  }
  // -- end fisheye4 start

  std::set<int> fixed(options.fixed_params.begin(), options.fixed_params.end());
  if (options.fix_principal_point) fixed.insert({2, 3});
  if (options.fix_aspect_ratio) fixed.insert(1);
  if (options.fix_k3) fixed.insert(8);  // k3 is parameter 8 in opencv5 and opencv8
  const int n = num_params(options.model);

  // Stage 1 holds the distortion at zero, so that a strongly distorting lens (fisheye)
  // first gets a sensible focal length and poses; stage 2 frees everything. With the bias
  // model, cheap plain solves on bias-shifted observations run first: they leave the
  // expensive model only the last few iterations.
  CostSpec plain{options.model, aspect, false, grid.radius_m};
  if (options.board_warp) {
    plain.warp = true;
    plain.board_lo = plain.board_hi = object.front().head<2>();
    for (const Eigen::Vector3d& o : object) {
      plain.board_lo = plain.board_lo.cwiseMin(o.head<2>());
      plain.board_hi = plain.board_hi.cwiseMax(o.head<2>());
    }
  }
  CostSpec spec = plain;
  spec.bias_model = options.bias == BiasCorrection::model;
  // Points a partial view did not observe are never inliers.
  std::vector<std::vector<bool>> inlier(obs.size(), std::vector<bool>(object.size(), true));
  for (size_t k = 0; k < used.size(); ++k)
    for (size_t i = 0; i < object.size(); ++i) inlier[k][i] = views[used[k]].observed(i);
  if (n > 4) {
    std::set<int> stage1 = fixed;
    for (int i = 4; i < n; ++i) stage1.insert(i);
    solve(plain, &p, obs, inlier, object, stage1, options, false, Precision::start);
  }
  if (spec.bias_model) {
    // Fixed-point start for the bias model: solve the cheap problem with the observations
    // shifted by the bias predicted at the current estimate, twice (from the stage-1
    // estimate, then from that solution). The autodiff solve through the model then starts
    // within a few thousandths of a pixel of its optimum.
    for (int round = 0; round < 2; ++round) {
      CameraIntrinsics current{options.model, width, height, p.intrinsics};
      if (aspect > 0.0) current.params[1] = current.params[0] * aspect;
      std::vector<std::vector<Eigen::Vector2d>> shifted = obs;
      for (size_t v = 0; v < obs.size(); ++v) {
        const std::vector<Eigen::Vector2d> bias = predicted_bias(current, pose_of(p.poses[v]), object, grid.radius_m);
        for (size_t i = 0; i < object.size(); ++i) shifted[v][i] -= bias[i];
      }
      solve(plain, &p, shifted, inlier, object, fixed, options, false, Precision::start);
    }
  }
  SolveOutput out;
  int rounds = 0;
  for (;;) {
    const bool last = options.outlier_k_sigma <= 0.0 || rounds >= options.max_outlier_rounds;
    out = solve(spec, &p, obs, inlier, object, fixed, options, last && options.compute_covariance);
    if (last) break;
    // k-sigma rejection per coordinate, sigma from the inliers' RMS.
    const Residuals r = compute_residuals(spec, p, obs, object);
    double sum_sq = 0.0;
    int count = 0;
    for (size_t v = 0; v < obs.size(); ++v)
      for (size_t i = 0; i < object.size(); ++i)
        if (inlier[v][i]) sum_sq += r.per_point[v][i].squaredNorm(), count += 2;
    const double sigma = std::sqrt(sum_sq / std::max(count, 1));
    const double limit = std::max(options.outlier_k_sigma * sigma, options.outlier_min_px);
    int rejected = 0;
    for (size_t v = 0; v < obs.size(); ++v)
      for (size_t i = 0; i < object.size(); ++i)
        if (inlier[v][i] && r.per_point[v][i].cwiseAbs().maxCoeff() > limit) {
          inlier[v][i] = false;
          result.outliers.push_back({used[v], static_cast<int>(i)});
          ++rejected;
        }
    ++rounds;
    if (rejected == 0) {
      if (options.compute_covariance) out = solve(spec, &p, obs, inlier, object, fixed, options, true);
      break;
    }
  }

  // Results.
  if (aspect > 0.0) p.intrinsics[1] = p.intrinsics[0] * aspect;
  result.intrinsics.params = p.intrinsics;
  result.param_stddev = out.stddev;
  result.param_covariance = out.covariance;
  result.full_covariance = out.full_covariance;
  result.observation_sigma_px = out.observation_sigma_px;
  if (options.board_warp) {
    result.calobject_warp_m = {p.warp[0], p.warp[1]};
    const std::size_t total = static_cast<std::size_t>(n) + 6 * used.size() + 2;
    if (result.full_covariance.size() == total * total)
      for (std::size_t k = total - 2; k < total; ++k)
        result.calobject_warp_sigma_m.push_back(std::sqrt(std::max(0.0, result.full_covariance[k * total + k])));
  }
  result.solver_summary = out.summary.BriefReport();
  result.iterations = static_cast<int>(out.summary.iterations.size());
  const Residuals r = compute_residuals(spec, p, obs, object);
  result.residuals_px.assign(views.size(), {});
  result.bias_px.assign(views.size(), {});
  result.view_rms_px.assign(views.size(), 0.0);
  double total_sq = 0.0;
  int total_n = 0;
  for (size_t k = 0; k < used.size(); ++k) {
    const int v = used[k];
    result.view_used[v] = true;
    result.cam_from_board[v] = pose_of(p.poses[k]);
    result.residuals_px[v] = r.per_point[k];
    for (size_t i = 0; i < object.size(); ++i)
      if (!views[v].observed(i)) result.residuals_px[v][i].setConstant(std::numeric_limits<double>::quiet_NaN());
    result.bias_px[v] = predicted_bias(result.intrinsics, result.cam_from_board[v], object, grid.radius_m);
    double sq = 0.0;
    int cnt = 0;
    for (size_t i = 0; i < object.size(); ++i)
      if (inlier[k][i]) sq += r.per_point[k][i].squaredNorm(), ++cnt;
    result.view_rms_px[v] = cnt > 0 ? std::sqrt(sq / cnt) : 0.0;
    total_sq += sq;
    total_n += cnt;
  }
  result.rms_reprojection_error_px = total_n > 0 ? std::sqrt(total_sq / total_n) : 0.0;
  if (!result.full_covariance.empty()) {
    std::vector<Eigen::Vector2d> region;
    for (size_t k = 0; k < used.size(); ++k)
      for (size_t i = 0; i < object.size(); ++i)
        if (inlier[k][i]) region.push_back(obs[k][i]);
    const ProjectionUncertainty u = projection_uncertainty(result, region_samples(region, 16.0), UncertaintyOptions{});
    result.projection_sigma_rms_px = u.rms_px;
    result.projection_sigma_max_px = u.max_px;
  }

  std::ostringstream msg;
  switch (out.summary.termination_type) {
    case ceres::CONVERGENCE:
      result.status = CalibrationStatus::converged;
      result.converged = true;
      msg << "converged";
      break;
    case ceres::NO_CONVERGENCE:
      result.status = CalibrationStatus::not_converged;
      msg << "did not converge in " << options.max_iterations << " iterations";
      break;
    default:
      result.status = CalibrationStatus::solver_failed;
      msg << "solver failed: " << out.summary.message;
      break;
  }
  msg << "; " << used.size() << " of " << views.size() << " views, RMS " << result.rms_reprojection_error_px
      << " px, " << result.outliers.size() << " outliers";
  if (options.compute_covariance && out.covariance.empty()) msg << "; covariance unavailable (rank-deficient)";
  result.message = msg.str();
  return result;
}

}  // namespace circlecal

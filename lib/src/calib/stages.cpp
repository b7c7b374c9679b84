// The stages shared by calibrate() and calibrate_rig() (stages.hpp).

#include "calib/stages.hpp"

#include <circlecal/circle_image.hpp>
#include <circlecal/projection_diff.hpp>

#include "calib/reprojection_cost.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <type_traits>
#include <utility>

namespace circlecal::calib {

namespace {

template <typename Cost, int... Blocks>
ceres::CostFunction* autodiff(Cost* cost, std::integer_sequence<int, Blocks...>) {
  return new ceres::AutoDiffCostFunction<Cost, 2, Cost::kNumParams, Blocks...>(cost);
}

// Calls f(cost, sizes) with the cost of one point, heap-allocated (f owns it), and the sizes
// of its parameter blocks after the intrinsics (a std::integer_sequence): one pose block
// (cam_from_board) or two (cam_from_ref, ref_from_board), then Warp... (2: the warp block;
// none).
template <int... Warp, typename Inner, typename F>
auto with_pose_blocks(Inner* inner, bool composed, F& f) {
  if (composed) return f(new ComposedPoseCost<Inner>(inner), std::integer_sequence<int, 6, 6, Warp...>{});
  return f(inner, std::integer_sequence<int, 6, Warp...>{});
}

template <typename F>
auto with_cost(const CostSpec& spec, const Eigen::Vector2d& observed, const Eigen::Vector3d& object, bool composed,
               F&& f) {
  return with_model(spec.model, [&](auto m) {
    using Model = decltype(m);
    using Plain = ReprojectionCost<Model>;
    using Bias = CircleCentreCost<Model>;
    if (spec.warp) {
      const Eigen::Vector2d span = (spec.board_hi - spec.board_lo).cwiseMax(1e-12);
      const double u = 2.0 * (object.x() - spec.board_lo.x()) / span.x() - 1.0;
      const double v = 2.0 * (object.y() - spec.board_lo.y()) / span.y() - 1.0;
      if (spec.bias_model)
        return with_pose_blocks<2>(
            new WarpedCost<Bias>(new Bias(observed, object, spec.radius_m, spec.aspect, kBiasModelSamples), u, v),
            composed, f);
      return with_pose_blocks<2>(new WarpedCost<Plain>(new Plain(observed, object, spec.aspect), u, v), composed, f);
    }
    if (spec.bias_model)
      return with_pose_blocks(new Bias(observed, object, spec.radius_m, spec.aspect, kBiasModelSamples), composed, f);
    return with_pose_blocks(new Plain(observed, object, spec.aspect), composed, f);
  });
}

// The residual of a cost at double parameters: the functor itself, as
// AutoDiffCostFunction::Evaluate calls it without Jacobians.
template <typename Cost, std::size_t... I>
bool call_cost(const Cost& cost, const std::vector<double*>& blocks, double* residual, std::index_sequence<I...>) {
  return cost(blocks[0], blocks[I + 1]..., residual);
}

// The residual of one observed point. composed: the pose is two blocks, cam_from_ref then
// ref_from_board (x_cam = cam_from_ref(ref_from_board(x_board))).
ceres::CostFunction* make_cost(const CostSpec& spec, const Eigen::Vector2d& observed, const Eigen::Vector3d& object,
                               bool composed) {
  return with_cost(spec, observed, object, composed, [](auto* cost, auto sizes) -> ceres::CostFunction* {
    return autodiff(cost, sizes);
  });
}

ceres::LossFunction* make_loss(const CalibrationOptions& o) {
  switch (o.loss) {
    case RobustLoss::none: return nullptr;
    case RobustLoss::huber: return new ceres::HuberLoss(o.loss_scale_px);
    case RobustLoss::cauchy: return new ceres::CauchyLoss(o.loss_scale_px);
  }
  return nullptr;
}

}  // namespace

CostSpec plain_cost_spec(const CalibrationOptions& options, const GridSpec& grid,
                         const std::vector<Eigen::Vector3d>& object) {
  CostSpec spec;
  spec.model = options.model;
  spec.aspect = options.fix_aspect_ratio ? 1.0 : 0.0;
  spec.radius_m = grid.radius_m;
  if (options.board_warp) {
    spec.warp = true;
    spec.board_lo = spec.board_hi = object.front().head<2>();
    for (const Eigen::Vector3d& o : object) {
      spec.board_lo = spec.board_lo.cwiseMin(o.head<2>());
      spec.board_hi = spec.board_hi.cwiseMax(o.head<2>());
    }
  }
  return spec;
}

Pose pose_of(const Pose6& x) {
  Pose pose;
  pose.rotation_rad = Eigen::Vector3d(x[0], x[1], x[2]);
  pose.translation_m = Eigen::Vector3d(x[3], x[4], x[5]);
  return pose;
}

Pose6 pose6_of(const Pose& p) {
  return {p.rotation_rad.x(), p.rotation_rad.y(), p.rotation_rad.z(),
          p.translation_m.x(), p.translation_m.y(), p.translation_m.z()};
}

namespace {

// The parameter blocks of group g's residuals, in the cost's order.
std::vector<double*> blocks_of(const Observations& obs, const ObservationGroup& g) {
  std::vector<double*> b = {g.intrinsics};
  if (g.cam_from_ref) b.push_back(g.cam_from_ref);
  b.push_back(g.pose);
  if (g.spec->warp) b.push_back(obs.warp);
  return b;
}

}  // namespace

int add_residuals(const Observations& obs, const CalibrationOptions& options, bool plain, ceres::Problem* problem) {
  int residual_count = 0;
  const std::vector<Eigen::Vector3d>& object = *obs.object;
  for (size_t g = 0; g < obs.groups.size(); ++g) {
    const ObservationGroup& group = obs.groups[g];
    CostSpec spec = *group.spec;
    if (plain) spec.bias_model = false;
    const std::vector<double*> blocks = blocks_of(obs, group);
    for (size_t i = 0; i < object.size(); ++i) {
      if (!obs.inlier[g][i]) continue;
      ceres::LossFunction* loss = make_loss(options);
      if (group.weight != 1.0) loss = new ceres::ScaledLoss(loss, group.weight * group.weight, ceres::TAKE_OWNERSHIP);
      problem->AddResidualBlock(make_cost(spec, (*group.observed)[i], object[i], group.cam_from_ref != nullptr), loss,
                                blocks);
      residual_count += 2;
    }
  }
  return residual_count;
}

std::set<int> held_params(const CalibrationOptions& options) {
  std::set<int> fixed(options.fixed_params.begin(), options.fixed_params.end());
  if (options.fix_principal_point) fixed.insert({2, 3});
  if (options.fix_aspect_ratio) fixed.insert(1);
  if (options.fix_k3) fixed.insert(lens_model_info(options.model).fix_k3_param);
  return fixed;
}

void tie_aspect(CompactCovariance* covariance, int offset, double aspect) {
  covariance->map.row(offset + 1) = aspect * covariance->map.row(offset);
}

void hold_params(double* block, int n, const std::set<int>& fixed, ceres::Problem* problem) {
  if (!problem->HasParameterBlock(block)) return;
  if (static_cast<int>(fixed.size()) >= n) {
    problem->SetParameterBlockConstant(block);
  } else if (!fixed.empty()) {
    problem->SetManifold(block, new ceres::SubsetManifold(n, std::vector<int>(fixed.begin(), fixed.end())));
  }
}

std::vector<std::vector<Eigen::Vector2d>> evaluate_residuals(const Observations& obs) {
  const std::vector<Eigen::Vector3d>& object = *obs.object;
  std::vector<std::vector<Eigen::Vector2d>> out(obs.groups.size());
  for (size_t g = 0; g < obs.groups.size(); ++g) {
    const ObservationGroup& group = obs.groups[g];
    const std::vector<double*> blocks = blocks_of(obs, group);
    for (size_t i = 0; i < object.size(); ++i) {
      double res[2] = {0.0, 0.0};
      const bool ok = with_cost(*group.spec, (*group.observed)[i], object[i], group.cam_from_ref != nullptr,
                                [&](auto* cost, auto sizes) {
                                  const std::unique_ptr<std::remove_pointer_t<decltype(cost)>> owned(cost);
                                  return call_cost(*cost, blocks, res, std::make_index_sequence<sizes.size()>{});
                                });
      if (!ok) res[0] = res[1] = std::numeric_limits<double>::quiet_NaN();
      out[g].emplace_back(res[0], res[1]);
    }
  }
  return out;
}

double inlier_sum_sq(const Observations& obs, const std::vector<std::vector<Eigen::Vector2d>>& residuals) {
  double sum_sq = 0.0;
  for (size_t g = 0; g < residuals.size(); ++g)
    for (size_t i = 0; i < residuals[g].size(); ++i)
      if (obs.inlier[g][i]) sum_sq += (obs.groups[g].weight * residuals[g][i]).squaredNorm();
  return sum_sq;
}

void add_group_sum_sq(const Observations& obs, size_t g, const std::vector<std::vector<Eigen::Vector2d>>& residuals,
                      double* sum_sq, int* count) {
  for (size_t i = 0; i < residuals[g].size(); ++i)
    if (obs.inlier[g][i]) *sum_sq += residuals[g][i].squaredNorm(), ++*count;
}

ceres::Solver::Options solver_options(const CalibrationOptions& options, bool bias_model, Precision precision) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = options.max_iterations;
  // The plain problem is solved to the last digits (it is cross-checked against OpenCV to
  // sigma/10). The bias model starts at the fixed point of the cheap problem, within a few
  // thousandths of a pixel: 1e-9 relative steps (1e-6 px on fx ~ 1000) end it. A starting
  // stage (distortion held at zero, or the bias model's fixed-point rounds) only needs to
  // land near the solution.
  const double tol = precision == Precision::start ? 1e-8 : bias_model ? 1e-9 : 1e-14;
  so.function_tolerance = tol;
  so.gradient_tolerance = 1e-2 * tol;
  so.parameter_tolerance = tol;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  return so;
}

namespace {

// The inverse of a symmetric positive definite matrix by its eigen decomposition; false
// when its reciprocal condition is below 1e-14 (as ceres's DENSE_SVD).
bool invert_spd(const Eigen::MatrixXd& a, Eigen::MatrixXd* inverse) {
  if (a.rows() == 0) {
    inverse->resize(0, 0);
    return true;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(a);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::VectorXd lambda = eig.eigenvalues();
  if (!(lambda.minCoeff() > 1e-14 * lambda.maxCoeff())) return false;
  *inverse = eig.eigenvectors() * lambda.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  return true;
}

}  // namespace

CompactCovariance inverse_jtj(ceres::Problem* problem, const std::vector<double*>& blocks,
                              const std::vector<int>& block_size, const std::vector<bool>& eliminate,
                              std::vector<bool>* held_columns) {
  std::vector<bool>& held = *held_columns;
  // A block every point of which was rejected has no residual: held (else a zero column, and
  // Ceres aborts on a block it does not know).
  std::vector<bool> no_residual(blocks.size(), false);
  for (size_t b = 0, col = 0; b < blocks.size(); col += block_size[b], ++b)
    if (!problem->HasParameterBlock(blocks[b])) {
      problem->AddParameterBlock(blocks[b], block_size[b]);
      std::fill(held.begin() + col, held.begin() + col + block_size[b], true);
      no_residual[b] = true;
    }
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = blocks;
  eo.num_threads = 1;
  const int total = static_cast<int>(held.size());
  ceres::CRSMatrix jac;
  if (!problem->Evaluate(eo, nullptr, nullptr, nullptr, &jac) || jac.num_cols != total) return {};
  // Columns: the kept ones (free, in no eliminated block) get an index in [0, m); each
  // eliminated block e its 6-or-so columns.
  std::vector<int> kept_index(total, -1), block_of(total, -1), offset_in_block(total, 0);
  std::vector<int> kept_cols;
  std::vector<int> elim_start, elim_size;  // per eliminated block: first column, size
  for (int b = 0, col = 0; b < static_cast<int>(blocks.size()); ++b) {
    const int size = block_size[b];
    const bool elim = eliminate[b] && !no_residual[b];
    if (elim) {
      elim_start.push_back(col);
      elim_size.push_back(size);
    }
    for (int k = 0; k < size; ++k, ++col) {
      if (elim) {
        block_of[col] = static_cast<int>(elim_start.size()) - 1;
        offset_in_block[col] = k;
      } else if (!held[col]) {
        kept_index[col] = static_cast<int>(kept_cols.size());
        kept_cols.push_back(col);
      }
    }
  }
  const int m = static_cast<int>(kept_cols.size());
  const int ne = static_cast<int>(elim_start.size());
  // J^T J in blocks: A (kept x kept), B_e (kept x block e), D_e (block e); a row touches at
  // most one eliminated block.
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(m, m);
  std::vector<Eigen::MatrixXd> bmat(ne), dmat(ne);
  for (int e = 0; e < ne; ++e) {
    bmat[e] = Eigen::MatrixXd::Zero(m, elim_size[e]);
    dmat[e] = Eigen::MatrixXd::Zero(elim_size[e], elim_size[e]);
  }
  for (int row = 0; row < jac.num_rows; ++row) {
    int e = -1;
    for (int x = jac.rows[row]; x < jac.rows[row + 1]; ++x) {
      const int bx = block_of[jac.cols[x]];
      if (bx < 0) continue;
      if (e >= 0 && bx != e) return {};  // two eliminated blocks in one residual: not this structure
      e = bx;
    }
    for (int x = jac.rows[row]; x < jac.rows[row + 1]; ++x) {
      const int cx = jac.cols[x];
      for (int y = jac.rows[row]; y < jac.rows[row + 1]; ++y) {
        const int cy = jac.cols[y];
        const double v = jac.values[x] * jac.values[y];
        if (kept_index[cx] >= 0 && kept_index[cy] >= 0) a(kept_index[cx], kept_index[cy]) += v;
        else if (kept_index[cx] >= 0 && block_of[cy] >= 0) bmat[e](kept_index[cx], offset_in_block[cy]) += v;
        else if (block_of[cx] >= 0 && block_of[cy] >= 0) dmat[e](offset_in_block[cx], offset_in_block[cy]) += v;
      }
    }
  }
  // Jacobi scaling (unit diagonal) before the inversions, for their rank checks.
  auto scale_of = [](double d) { return d > 0.0 ? 1.0 / std::sqrt(d) : 0.0; };
  Eigen::VectorXd sk(m);
  for (int i = 0; i < m; ++i) sk[i] = scale_of(a(i, i));
  a = sk.asDiagonal() * a * sk.asDiagonal();
  // Schur complement S = A - sum_e B_e D_e^-1 B_e^T; G_e = D_e^-1 B_e^T.
  std::vector<Eigen::MatrixXd> dinv(ne), g(ne);
  std::vector<Eigen::VectorXd> se(ne);
  Eigen::MatrixXd schur = a;
  for (int e = 0; e < ne; ++e) {
    se[e].resize(elim_size[e]);
    for (int i = 0; i < elim_size[e]; ++i) se[e][i] = scale_of(dmat[e](i, i));
    const Eigen::MatrixXd d = se[e].asDiagonal() * dmat[e] * se[e].asDiagonal();
    const Eigen::MatrixXd b = sk.asDiagonal() * bmat[e] * se[e].asDiagonal();
    if (!invert_spd(d, &dinv[e])) return {};
    g[e] = dinv[e] * b.transpose();
    schur.noalias() -= b * g[e];
  }
  CompactCovariance out;
  if (!invert_spd(0.5 * (schur + schur.transpose()), &out.shared)) return {};
  // The inverse, scaled back: [S^-1, -S^-1 G^T; -G S^-1, D^-1 + G S^-1 G^T], i.e. map rows
  // sk (kept) and -se G (eliminated), blocks se D^-1 se.
  out.map = Eigen::MatrixXd::Zero(total, m);
  for (int i = 0; i < m; ++i) out.map(kept_cols[i], i) = sk[i];
  for (int e = 0; e < ne; ++e) {
    out.map.middleRows(elim_start[e], elim_size[e]) = -(se[e].asDiagonal() * g[e]);
    out.block_start.push_back(elim_start[e]);
    out.block.push_back(se[e].asDiagonal() * dinv[e] * se[e].asDiagonal());
  }
  return out;
}

void scale_covariance(CompactCovariance* covariance, double factor) {
  covariance->shared *= factor;
  for (Eigen::MatrixXd& b : covariance->block) b *= factor;
}

CompactCovariance scaled_inverse_jtj(const Observations& obs, const CalibrationOptions& options,
                                     const CovarianceColumns& columns,
                                     const std::vector<std::pair<int, double>>& aspect_ties, int residual_count,
                                     const std::vector<std::vector<Eigen::Vector2d>>& residuals, double* sigma_px) {
  // With the bias model, the plain residuals' Jacobian at the same parameters: the bias
  // changes it by ~1e-4 of itself (its derivatives are the bias's, a fraction of a pixel,
  // against the projection's), which leaves sigma the same to ~1e-4, for a third of the cost.
  ceres::Problem jacobian_problem;
  add_residuals(obs, options, true, &jacobian_problem);
  std::vector<bool> held = columns.held;
  CompactCovariance covariance =
      inverse_jtj(&jacobian_problem, columns.blocks, columns.block_size, columns.eliminate, &held);
  // Ceres' covariance assumes unit residual variance; scale by the estimated one (raw
  // residuals, also under a robust loss). The free parameters: the columns not held (nor
  // left out for want of a residual).
  const int dof = residual_count - static_cast<int>(std::count(held.begin(), held.end(), false));
  if (covariance.empty() || dof <= 0) return {};
  const double variance = inlier_sum_sq(obs, residuals) / dof;
  *sigma_px = std::sqrt(variance);
  for (const auto& [offset, aspect] : aspect_ties) tie_aspect(&covariance, offset, aspect);
  scale_covariance(&covariance, variance);
  return covariance;
}

void fill_covariance_results(CompactCovariance covariance, int n, bool warp, CalibrationResult* result) {
  if (covariance.empty()) return;
  result->compact_covariance = std::move(covariance);
  result->full_covariance = full_covariance_of(result->compact_covariance);
  const Eigen::MatrixXd intrinsics = covariance_block(result->compact_covariance, 0, n);
  result->param_covariance.resize(static_cast<size_t>(n) * n);
  result->param_stddev.resize(n);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < n; ++k) result->param_covariance[static_cast<size_t>(i) * n + k] = intrinsics(i, k);
    result->param_stddev[i] = std::sqrt(std::max(0.0, intrinsics(i, i)));
  }
  if (warp) {
    const int total = result->compact_covariance.size();
    const Eigen::MatrixXd w = covariance_block(result->compact_covariance, total - 2, 2);
    for (int k = 0; k < 2; ++k) result->calobject_warp_sigma_m.push_back(std::sqrt(std::max(0.0, w(k, k))));
  }
}

CompactCovariance transformed_covariance(const CompactCovariance& covariance,
                                         const Eigen::SparseMatrix<double, Eigen::RowMajor>& a) {
  CompactCovariance out;
  out.shared = covariance.shared;
  out.map = a * covariance.map;
  const Eigen::SparseMatrix<double, Eigen::ColMajor> by_col = a;
  for (std::size_t b = 0; b < covariance.block.size(); ++b) {
    const int s = covariance.block_start[b], z = static_cast<int>(covariance.block[b].rows());
    int lo = static_cast<int>(a.rows()), hi = -1;  // the rows of A on this block's columns
    for (int c = s; c < s + z; ++c)
      for (Eigen::SparseMatrix<double, Eigen::ColMajor>::InnerIterator it(by_col, c); it; ++it)
        lo = std::min(lo, static_cast<int>(it.row())), hi = std::max(hi, static_cast<int>(it.row()));
    if (hi < lo) continue;
    const Eigen::MatrixXd ab = Eigen::MatrixXd(by_col.block(lo, s, hi - lo + 1, z));
    out.block_start.push_back(lo);
    out.block.push_back(ab * covariance.block[b] * ab.transpose());
  }
  return out;
}

std::vector<double> full_covariance_of(const CompactCovariance& covariance) {
  const int size = covariance.size();
  if (size > full_covariance_max_size) return {};
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> full =
      covariance_block(covariance, 0, size);
  return std::vector<double>(full.data(), full.data() + full.size());
}

std::vector<PointIndex> refine_with_outlier_rounds(const CalibrationOptions& options, Observations* obs,
                                                   const std::function<ceres::Solver::Summary()>& solve) {
  std::vector<PointIndex> outliers;
  int rounds = 0;
  for (;;) {
    const bool last = options.outlier_k_sigma <= 0.0 || rounds >= options.max_outlier_rounds;
    solve();
    if (last) break;
    // k-sigma rejection per coordinate, sigma from the inliers' RMS.
    const auto r = evaluate_residuals(*obs);
    const double sum_sq = inlier_sum_sq(*obs, r);
    int count = 0;
    for (const std::vector<bool>& in : obs->inlier) count += 2 * static_cast<int>(std::count(in.begin(), in.end(), true));
    const double sigma = std::sqrt(sum_sq / std::max(count, 1));
    int rejected = 0;
    for (size_t g = 0; g < r.size(); ++g)
      for (size_t i = 0; i < r[g].size(); ++i)
        if (obs->inlier[g][i] && obs->groups[g].weight * r[g][i].cwiseAbs().maxCoeff() > options.outlier_k_sigma * sigma &&
            r[g][i].cwiseAbs().maxCoeff() > options.outlier_min_px) {
          obs->inlier[g][i] = false;
          outliers.push_back({static_cast<int>(g), static_cast<int>(i)});
          ++rejected;
        }
    ++rounds;
    if (rejected == 0) {
      if (options.compute_covariance) solve();
      break;
    }
  }
  return outliers;
}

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

void fill_view_results(const std::vector<ViewObservation>& views, const std::vector<int>& used,
                       const std::vector<Pose>& cam_from_board, const std::vector<std::vector<Eigen::Vector2d>>& residuals,
                       const std::vector<std::vector<bool>>& inlier, const std::vector<Eigen::Vector3d>& object,
                       double radius_m, CalibrationResult* result) {
  result->cam_from_board.assign(views.size(), Pose{});
  result->view_used.assign(views.size(), false);
  result->residuals_px.assign(views.size(), {});
  result->bias_px.assign(views.size(), {});
  result->view_rms_px.assign(views.size(), 0.0);
  double total_sq = 0.0;
  int total_n = 0;
  std::vector<Eigen::Vector2d> region;
  for (size_t k = 0; k < used.size(); ++k) {
    const int v = used[k];
    result->view_used[v] = true;
    result->cam_from_board[v] = cam_from_board[k];
    result->residuals_px[v] = residuals[k];
    for (size_t i = 0; i < object.size(); ++i)
      if (!views[v].observed(i)) result->residuals_px[v][i].setConstant(std::numeric_limits<double>::quiet_NaN());
    result->bias_px[v] = predicted_bias(result->intrinsics, result->cam_from_board[v], object, radius_m);
    double sq = 0.0;
    int cnt = 0;
    for (size_t i = 0; i < object.size(); ++i)
      if (inlier[k][i]) sq += residuals[k][i].squaredNorm(), ++cnt, region.push_back(views[v].points_px[i]);
    result->view_rms_px[v] = cnt > 0 ? std::sqrt(sq / cnt) : 0.0;
    total_sq += sq;
    total_n += cnt;
  }
  result->rms_reprojection_error_px = total_n > 0 ? std::sqrt(total_sq / total_n) : 0.0;
  if (!result->compact_covariance.empty()) {
    const ProjectionUncertainty u = projection_uncertainty(*result, region_samples(region, 16.0), UncertaintyOptions{});
    result->projection_sigma_rms_px = u.rms_px;
    result->projection_sigma_max_px = u.max_px;
  }
}

CalibrationStatus status_of(const ceres::Solver::Summary& summary, int max_iterations, std::ostringstream* msg) {
  switch (summary.termination_type) {
    case ceres::CONVERGENCE:
      *msg << "converged";
      return CalibrationStatus::converged;
    case ceres::NO_CONVERGENCE:
      *msg << "did not converge in " << max_iterations << " iterations";
      return CalibrationStatus::not_converged;
    default:
      *msg << "solver failed: " << summary.message;
      return CalibrationStatus::solver_failed;
  }
}

}  // namespace circlecal::calib

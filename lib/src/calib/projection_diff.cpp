#include <circlecal/projection_diff.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace circlecal {

namespace {

constexpr double kTargetPx = 1e-12;  // converged
constexpr double kAcceptPx = 1e-9;   // the floating-point floor is far below this

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// project((x, y, 1)) - target, or nullopt when the model refuses the point.
std::optional<Eigen::Vector2d> residual(const CameraIntrinsics& camera, const Eigen::Vector2d& n,
                                        const Eigen::Vector2d& target) {
  const std::optional<Eigen::Vector2d> q = project(camera, Eigen::Vector3d(n.x(), n.y(), 1.0));
  if (!q || !q->allFinite()) return std::nullopt;
  return Eigen::Vector2d(*q - target);
}

std::optional<Eigen::Matrix2d> jacobian(const CameraIntrinsics& camera, const Eigen::Vector2d& n,
                                        const Eigen::Vector2d& target) {
  Eigen::Matrix2d j;
  for (int k = 0; k < 2; ++k) {
    const double h = 1e-7 * std::max(1.0, std::abs(n[k]));
    Eigen::Vector2d lo = n, hi = n;
    lo[k] -= h;
    hi[k] += h;
    const auto flo = residual(camera, lo, target), fhi = residual(camera, hi, target);
    if (!flo || !fhi) return std::nullopt;
    j.col(k) = (*fhi - *flo) / (2.0 * h);
  }
  return j;
}

bool point_in_hull(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& q) {
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    // Signed distance of q from the edge line, tolerant to rounding for points on it.
    if (cross(a, b, q) < -1e-9 * (b - a).norm() * std::max(1.0, (q - a).norm())) return false;
  }
  return true;
}

}  // namespace

bool ProjectionDiffOptions::IsValid(std::string* error) const {
  if (!(grid_step_px > 0.0) || !std::isfinite(grid_step_px)) {
    if (error) *error = "grid_step_px must be a positive number";
    return false;
  }
  return true;
}

std::optional<Eigen::Vector3d> unproject(const CameraIntrinsics& camera, const Eigen::Vector2d& px) {
  if (static_cast<int>(camera.params.size()) != num_params(camera.model) || !px.allFinite()) return std::nullopt;
  const double fx = camera.params[0], fy = camera.params[1], cx = camera.params[2], cy = camera.params[3];
  if (!(fx != 0.0 && fy != 0.0)) return std::nullopt;
  Eigen::Vector2d n((px.x() - cx) / fx, (px.y() - cy) / fy);  // the undistorted guess
  std::optional<Eigen::Vector2d> f = residual(camera, n, px);
  if (!f) return std::nullopt;
  double err = f->norm();
  for (int it = 0; it < 100 && err > kTargetPx; ++it) {
    const std::optional<Eigen::Matrix2d> j = jacobian(camera, n, px);
    if (!j || !(std::abs(j->determinant()) > 0.0)) break;
    const Eigen::Vector2d step = -j->partialPivLu().solve(*f);
    // Damped: halve the step until the residual decreases.
    bool improved = false;
    for (double s = 1.0; s > 1e-6; s *= 0.5) {
      const Eigen::Vector2d trial = n + s * step;
      const std::optional<Eigen::Vector2d> ft = residual(camera, trial, px);
      if (ft && ft->norm() < err) {
        n = trial;
        f = ft;
        err = ft->norm();
        improved = true;
        break;
      }
    }
    if (!improved) break;  // at the floating-point floor, or stuck
  }
  if (!(err <= kAcceptPx)) return std::nullopt;
  // A solution beyond the fold of the distortion is not the model's inverse: there the
  // local map flips orientation, or the radial factor has turned negative and the point
  // lies on the other side of the centre from the distorted one.
  const std::optional<Eigen::Matrix2d> j = jacobian(camera, n, px);
  if (!j || !(j->determinant() * fx * fy > 0.0)) return std::nullopt;
  const Eigen::Vector2d m((px.x() - cx) / fx, (px.y() - cy) / fy);
  if (n.dot(m) < 0.0) return std::nullopt;
  return Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
}

std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> points) {
  points.erase(std::remove_if(points.begin(), points.end(), [](const Eigen::Vector2d& p) { return !p.allFinite(); }),
               points.end());
  std::sort(points.begin(), points.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  if (points.size() < 3) return points;
  // Andrew's monotone chain.
  std::vector<Eigen::Vector2d> hull(2 * points.size());
  std::size_t k = 0;
  for (const Eigen::Vector2d& p : points) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0.0) --k;
    hull[k++] = p;
  }
  for (std::size_t i = points.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i]) <= 0.0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);
  return hull;
}

std::vector<Eigen::Vector2d> region_samples(const std::vector<Eigen::Vector2d>& region_points_px, double step_px) {
  std::vector<Eigen::Vector2d> pixels;
  const std::vector<Eigen::Vector2d> hull = convex_hull(region_points_px);
  if (hull.size() < 3 || !(step_px > 0.0) || !std::isfinite(step_px)) return pixels;
  Eigen::Vector2d lo = hull.front(), hi = hull.front();
  for (const Eigen::Vector2d& p : hull) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (double j = std::ceil(lo.y() / step_px); j * step_px <= hi.y(); j += 1.0)
    for (double i = std::ceil(lo.x() / step_px); i * step_px <= hi.x(); i += 1.0) {
      const Eigen::Vector2d q(i * step_px, j * step_px);
      if (point_in_hull(hull, q)) pixels.push_back(q);
    }
  return pixels;
}

ProjectionDiffResult projection_difference(const CameraIntrinsics& a, const CameraIntrinsics& b,
                                           const std::vector<Eigen::Vector2d>& region_points_px,
                                           const ProjectionDiffOptions& options) {
  ProjectionDiffResult result;
  if (!options.IsValid(nullptr)) return result;
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> rays_a, rays_b;
  result.samples_px = region_samples(region_points_px, options.grid_step_px);
  std::vector<std::size_t> index;  // into samples_px
  for (std::size_t s = 0; s < result.samples_px.size(); ++s) {
    const Eigen::Vector2d& q = result.samples_px[s];
    const auto va = unproject(a, q);
    const auto vb = unproject(b, q);
    if (!va || !vb) continue;
    index.push_back(s);
    pixels.push_back(q);
    rays_a.push_back(*va);
    rays_b.push_back(*vb);
  }
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  if (options.fit_rotation && !pixels.empty()) {
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    for (std::size_t k = 0; k < pixels.size(); ++k) h += rays_a[k] * rays_b[k].transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
    r = svd.matrixV() * d * svd.matrixU().transpose();
  }
  double sum2 = 0.0;
  result.diff_px.assign(result.samples_px.size(), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t k = 0; k < pixels.size(); ++k) {
    const std::optional<Eigen::Vector2d> qb = project(b, r * rays_a[k]);
    if (!qb) continue;
    const double e = (*qb - pixels[k]).norm();
    result.diff_px[index[k]] = e;
    sum2 += e * e;
    result.max_px = std::max(result.max_px, e);
    ++result.count;
  }
  if (result.count > 0) result.rms_px = std::sqrt(sum2 / result.count);
  result.b_from_a = r;
  return result;
}

bool UncertaintyOptions::IsValid(std::string* error) const {
  if (!(range_m >= 0.0) || !std::isfinite(range_m)) {
    if (error) *error = "the uncertainty range must be a positive number of metres (0: at infinity)";
    return false;
  }
  return true;
}

namespace {

// What Var(q) needs of a calibration, whatever the pixel. The perturbed mean point is
//   p' = p + sum_k (dp'/d pose_k) d pose_k,  dp'/d r_kc = E_kc (p - t_k) / U,  dp'/d t_kc = e_c / U
// with E_kc = (dR/dr_c)(r_k) R_k^T (central differences) and, at infinity, no t_k terms
// and no translation columns: dp'/d[poses] = sum_j pt_j B_j with pt = (1, p_x, p_y, p_z),
// B_j constant. So W C W^T = sum_jl pt_j pt_l P_jl and W C_[poses, intrinsics] =
// sum_j pt_j R_j with P_jl = B_j C B_l^T, R_j = B_j C_[:, intrinsics]: computed once here,
// each pixel then costs O(n^2) instead of O(columns^2).
struct UncertaintyBasis {
  int n = 0;
  Eigen::MatrixXd c_ii;                          // n x n
  std::array<Eigen::MatrixXd, 4> r;              // 3 x n
  std::array<std::array<Eigen::Matrix3d, 4>, 4> p;
};

std::optional<UncertaintyBasis> uncertainty_basis(const CalibrationResult& calibration, const UncertaintyOptions& options) {
  const CameraIntrinsics& camera = calibration.intrinsics;
  const int n = static_cast<int>(camera.params.size());
  std::vector<const Pose*> poses;
  for (std::size_t v = 0; v < calibration.cam_from_board.size(); ++v)
    if (calibration.used(v)) poses.push_back(&calibration.cam_from_board[v]);
  // [intrinsics, poses] and, with the board warp, its 2 parameters last (q' does not depend
  // on them: their columns of J are zero).
  const int core = n + 6 * static_cast<int>(poses.size());
  const CompactCovariance& cov = calibration.compact_covariance;
  const int total = cov.size();
  if (!options.IsValid(nullptr) || n != num_params(camera.model) || poses.empty() ||
      (total != core && total != core + 2))
    return std::nullopt;
  const bool finite = options.range_m > 0.0;
  const double u = static_cast<double>(poses.size());
  std::array<Eigen::MatrixXd, 4> b;
  for (auto& m : b) m = Eigen::MatrixXd::Zero(3, total);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const int col = n + 6 * static_cast<int>(k);
    const Eigen::Matrix3d rt = rotation_matrix(poses[k]->rotation_rad).transpose();
    for (int c = 0; c < 3; ++c) {
      const double h = 1e-7;
      Eigen::Vector3d plus = poses[k]->rotation_rad, minus = plus;
      plus[c] += h;
      minus[c] -= h;
      const Eigen::Matrix3d e = (rotation_matrix(plus) - rotation_matrix(minus)) / (2.0 * h) * rt / u;
      for (int j = 0; j < 3; ++j) b[1 + j].col(col + c) = e.col(j);
      if (finite) {
        b[0].col(col + c) = -e * poses[k]->translation_m;
        b[0](c, col + 3 + c) = 1.0 / u;
      }
    }
  }
  UncertaintyBasis basis;
  basis.n = n;
  basis.c_ii = covariance_block(cov, 0, n);
  const Eigen::MatrixXd intrinsics = Eigen::MatrixXd::Identity(n, total);
  for (int j = 0; j < 4; ++j) {
    basis.r[j] = covariance_product(cov, b[j], intrinsics);
    for (int l = 0; l < 4; ++l) basis.p[j][l] = covariance_product(cov, b[j], b[l]);
  }
  return basis;
}

std::optional<Eigen::Matrix2d> covariance_at(const UncertaintyBasis& basis, const CameraIntrinsics& camera,
                                             const Eigen::Vector2d& q, const UncertaintyOptions& options) {
  const auto ray = unproject(camera, q);
  if (!ray) return std::nullopt;
  const bool finite = options.range_m > 0.0;
  // The mean over the frames of T_k T_k^-1 p is p itself.
  const Eigen::Vector3d p = finite ? Eigen::Vector3d(options.range_m * *ray) : *ray;
  const int n = basis.n;
  Eigen::MatrixXd ji(2, n);
  for (int i = 0; i < n; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(camera.params[i]));
    CameraIntrinsics plus = camera, minus = camera;
    plus.params[i] += h;
    minus.params[i] -= h;
    const auto qp = project(plus, p), qm = project(minus, p);
    if (!qp || !qm) return std::nullopt;
    ji.col(i) = (*qp - *qm) / (2.0 * h);
  }
  Eigen::Matrix<double, 2, 3> g;  // dq / dp
  for (int c = 0; c < 3; ++c) {
    const double h = 1e-7 * std::max(1.0, p.norm());
    Eigen::Vector3d plus = p, minus = p;
    plus[c] += h;
    minus[c] -= h;
    const auto qp = project(camera, plus), qm = project(camera, minus);
    if (!qp || !qm) return std::nullopt;
    g.col(c) = (*qp - *qm) / (2.0 * h);
  }
  const double pt[4] = {1.0, p.x(), p.y(), p.z()};
  Eigen::MatrixXd wc = Eigen::MatrixXd::Zero(3, n);  // W C_[poses, intrinsics]
  Eigen::Matrix3d wcw = Eigen::Matrix3d::Zero();     // W C_[poses, poses] W^T
  for (int j = 0; j < 4; ++j) {
    wc += pt[j] * basis.r[j];
    for (int l = 0; l < 4; ++l) wcw += pt[j] * pt[l] * basis.p[j][l];
  }
  const Eigen::Matrix2d cross_term = ji * wc.transpose() * g.transpose();
  const Eigen::Matrix2d var = ji * basis.c_ii * ji.transpose() + cross_term + cross_term.transpose() + g * wcw * g.transpose();
  if (!var.allFinite()) return std::nullopt;
  return var;
}

}  // namespace

std::optional<Eigen::Matrix2d> projection_covariance(const CalibrationResult& calibration, const Eigen::Vector2d& q,
                                                     const UncertaintyOptions& options) {
  const std::optional<UncertaintyBasis> basis = uncertainty_basis(calibration, options);
  if (!basis) return std::nullopt;
  return covariance_at(*basis, calibration.intrinsics, q, options);
}

ProjectionUncertainty projection_uncertainty(const CalibrationResult& calibration,
                                             const std::vector<Eigen::Vector2d>& samples_px,
                                             const UncertaintyOptions& options) {
  ProjectionUncertainty result;
  double sum2 = 0.0;
  const std::optional<UncertaintyBasis> basis = uncertainty_basis(calibration, options);
  for (const Eigen::Vector2d& q : samples_px) {
    const std::optional<Eigen::Matrix2d> var =
        basis ? covariance_at(*basis, calibration.intrinsics, q, options) : std::nullopt;
    if (!var) {
      result.sigma_px.push_back(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    const double sigma = std::sqrt(std::max(0.0, var->trace() / 2.0));
    result.sigma_px.push_back(sigma);
    sum2 += sigma * sigma;
    result.max_px = std::max(result.max_px, sigma);
    ++result.count;
  }
  if (result.count > 0) result.rms_px = std::sqrt(sum2 / result.count);
  return result;
}

std::vector<Eigen::Vector2d> image_samples(int width, int height, double step_px) {
  std::vector<Eigen::Vector2d> pixels;
  if (width <= 0 || height <= 0 || !(step_px > 0.0) || !std::isfinite(step_px)) return pixels;
  for (double y = 0.0; y <= height - 1; y += step_px)
    for (double x = 0.0; x <= width - 1; x += step_px) pixels.emplace_back(x, y);
  return pixels;
}

UncertaintySummary summarise_uncertainty(const CalibrationResult& calibration,
                                         const std::vector<Eigen::Vector2d>& observed_points_px,
                                         const UncertaintyOptions& options, double step_px) {
  UncertaintySummary s;
  s.range_m = options.range_m;
  s.step_px = step_px;
  s.observed = projection_uncertainty(calibration, region_samples(observed_points_px, step_px), options);
  s.image_samples_px = image_samples(calibration.intrinsics.width, calibration.intrinsics.height, step_px);
  s.image = projection_uncertainty(calibration, s.image_samples_px, options);
  return s;
}

}  // namespace circlecal

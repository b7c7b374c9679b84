#include <circlecal/projection_diff.hpp>

#include <Eigen/Dense>

#include <algorithm>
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

std::optional<Eigen::Matrix2d> projection_covariance(const CalibrationResult& calibration, const Eigen::Vector2d& q,
                                                     const UncertaintyOptions& options) {
  const CameraIntrinsics& camera = calibration.intrinsics;
  const int n = static_cast<int>(camera.params.size());
  std::vector<const Pose*> poses;
  for (std::size_t v = 0; v < calibration.cam_from_board.size(); ++v)
    if (v < calibration.view_used.size() && calibration.view_used[v]) poses.push_back(&calibration.cam_from_board[v]);
  // [intrinsics, poses] and, with the board warp, its 2 parameters last (q' does not depend
  // on them: their columns of J are zero).
  const int core = n + 6 * static_cast<int>(poses.size());
  const std::size_t size = calibration.full_covariance.size();
  const int total = size == static_cast<std::size_t>(core + 2) * (core + 2) ? core + 2 : core;
  if (!options.IsValid(nullptr) || n != num_params(camera.model) || poses.empty() ||
      size != static_cast<std::size_t>(total) * total)
    return std::nullopt;
  const auto ray = unproject(camera, q);
  if (!ray) return std::nullopt;
  const bool finite = options.range_m > 0.0;
  const Eigen::Vector3d p_cam = finite ? Eigen::Vector3d(options.range_m * *ray) : *ray;
  // The point in every board frame, and back (at infinity: rotations only).
  auto to_cam = [finite](const Pose& pose, const Eigen::Vector3d& p_board) -> Eigen::Vector3d {
    return finite ? transform(pose, p_board) : Eigen::Vector3d(rotation_matrix(pose.rotation_rad) * p_board);
  };
  const double u = static_cast<double>(poses.size());
  std::vector<Eigen::Vector3d> p_board;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Pose* pose : poses) {
    const Eigen::Matrix3d r = rotation_matrix(pose->rotation_rad);
    p_board.push_back(finite ? Eigen::Vector3d(r.transpose() * (p_cam - pose->translation_m))
                             : Eigen::Vector3d(r.transpose() * p_cam));
    mean += to_cam(*pose, p_board.back()) / u;
  }
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(2, total);
  for (int i = 0; i < n; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(camera.params[i]));
    CameraIntrinsics plus = camera, minus = camera;
    plus.params[i] += h;
    minus.params[i] -= h;
    const auto qp = project(plus, mean), qm = project(minus, mean);
    if (!qp || !qm) return std::nullopt;
    j.col(i) = (*qp - *qm) / (2.0 * h);
  }
  for (std::size_t k = 0; k < poses.size(); ++k) {
    for (int c = 0; c < 6; ++c) {
      if (!finite && c >= 3) break;  // at infinity the translations do not move q'
      const double h = c < 3 ? 1e-7 : 1e-7 * std::max(1.0, poses[k]->translation_m.norm());
      Pose plus = *poses[k], minus = *poses[k];
      if (c < 3) {
        plus.rotation_rad[c] += h;
        minus.rotation_rad[c] -= h;
      } else {
        plus.translation_m[c - 3] += h;
        minus.translation_m[c - 3] -= h;
      }
      const Eigen::Vector3d base = to_cam(*poses[k], p_board[k]);
      const auto qp = project(camera, mean + (to_cam(plus, p_board[k]) - base) / u);
      const auto qm = project(camera, mean + (to_cam(minus, p_board[k]) - base) / u);
      if (!qp || !qm) return std::nullopt;
      j.col(n + 6 * static_cast<int>(k) + c) = (*qp - *qm) / (2.0 * h);
    }
  }
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> cov(
      calibration.full_covariance.data(), total, total);
  const Eigen::Matrix2d var = j * cov * j.transpose();
  if (!var.allFinite()) return std::nullopt;
  return var;
}

ProjectionUncertainty projection_uncertainty(const CalibrationResult& calibration,
                                             const std::vector<Eigen::Vector2d>& samples_px,
                                             const UncertaintyOptions& options) {
  ProjectionUncertainty result;
  double sum2 = 0.0;
  for (const Eigen::Vector2d& q : samples_px) {
    const std::optional<Eigen::Matrix2d> var = projection_covariance(calibration, q, options);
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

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
  for (const Eigen::Vector2d& q : region_samples(region_points_px, options.grid_step_px)) {
    const auto va = unproject(a, q);
    const auto vb = unproject(b, q);
    if (!va || !vb) continue;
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
  for (std::size_t k = 0; k < pixels.size(); ++k) {
    const std::optional<Eigen::Vector2d> qb = project(b, r * rays_a[k]);
    if (!qb) continue;
    const double e = (*qb - pixels[k]).norm();
    sum2 += e * e;
    result.max_px = std::max(result.max_px, e);
    ++result.count;
  }
  if (result.count > 0) result.rms_px = std::sqrt(sum2 / result.count);
  result.b_from_a = r;
  return result;
}

ProjectionUncertainty projection_uncertainty(const CameraIntrinsics& camera, const std::vector<double>& covariance,
                                             const std::vector<Eigen::Vector2d>& region_points_px, double step_px) {
  ProjectionUncertainty result;
  const int n = static_cast<int>(camera.params.size());
  if (static_cast<int>(covariance.size()) != n * n || n != num_params(camera.model)) return result;
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> cov(covariance.data(), n,
                                                                                                     n);
  double sum2 = 0.0;
  for (const Eigen::Vector2d& q : region_samples(region_points_px, step_px)) {
    const auto ray = unproject(camera, q);
    if (!ray) continue;
    // d q / d params by central differences, the ray held fixed in the camera frame.
    Eigen::Matrix<double, 2, Eigen::Dynamic> j(2, n);
    bool ok = true;
    for (int i = 0; i < n && ok; ++i) {
      const double h = 1e-6 * std::max(1.0, std::abs(camera.params[i]));
      CameraIntrinsics plus = camera, minus = camera;
      plus.params[i] += h;
      minus.params[i] -= h;
      const auto qp = project(plus, *ray), qm = project(minus, *ray);
      ok = qp && qm;
      if (ok) j.col(i) = (*qp - *qm) / (2.0 * h);
    }
    if (!ok) continue;
    const double var = (j * cov * j.transpose()).trace();  // sigma_x^2 + sigma_y^2
    const double sigma = std::sqrt(std::max(0.0, var));
    sum2 += sigma * sigma;
    result.max_px = std::max(result.max_px, sigma);
    ++result.count;
  }
  if (result.count > 0) result.rms_px = std::sqrt(sum2 / result.count);
  return result;
}

}  // namespace circlecal

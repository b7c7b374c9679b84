#include "locate/fit.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace circlecal::locate_detail {

std::optional<CircleFit> fit_circle_kasa(const std::vector<Eigen::Vector2d>& points) {
  const std::size_t n = points.size();
  if (n < 3) return std::nullopt;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(n);
  // Eq. (11) on coordinates relative to the mean: the sums of x and y vanish, so
  // A = 2 [Sxx Sxy; Sxy Syy], B = [Sxxx + Sxyy; Sxxy + Syyy].
  double sxx = 0, sxy = 0, syy = 0, sxxx = 0, sxyy = 0, sxxy = 0, syyy = 0;
  for (const auto& p : points) {
    const double x = p.x() - mean.x(), y = p.y() - mean.y();
    sxx += x * x;
    sxy += x * y;
    syy += y * y;
    sxxx += x * x * x;
    sxyy += x * y * y;
    sxxy += x * x * y;
    syyy += y * y * y;
  }
  Eigen::Matrix2d a;
  a << 2 * sxx, 2 * sxy, 2 * sxy, 2 * syy;
  const Eigen::Vector2d b(sxxx + sxyy, sxxy + syyy);
  const double det = a.determinant();
  if (!(std::abs(det) > 1e-12 * (sxx + syy) * (sxx + syy))) return std::nullopt;
  const Eigen::Vector2d c = a.inverse() * b;
  CircleFit fit;
  fit.center = c + mean;
  fit.radius = std::sqrt(c.squaredNorm() + (sxx + syy) / static_cast<double>(n));
  if (!fit.center.allFinite() || !std::isfinite(fit.radius)) return std::nullopt;
  return fit;
}

std::optional<Ellipse> fit_ellipse_direct(const std::vector<Eigen::Vector2d>& points) {
  const std::size_t n = points.size();
  if (n < 6) return std::nullopt;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(n);
  double scale = 0.0;
  for (const auto& p : points) scale += (p - mean).norm();
  scale /= static_cast<double>(n);
  if (!(scale > 0.0)) return std::nullopt;
  // Halir & Flusser: D1 = [x^2 xy y^2], D2 = [x y 1].
  Eigen::Matrix3d s1 = Eigen::Matrix3d::Zero(), s2 = Eigen::Matrix3d::Zero(), s3 = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const double x = (p.x() - mean.x()) / scale, y = (p.y() - mean.y()) / scale;
    const Eigen::Vector3d d1(x * x, x * y, y * y), d2(x, y, 1.0);
    s1 += d1 * d1.transpose();
    s2 += d1 * d2.transpose();
    s3 += d2 * d2.transpose();
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu3(s3);
  if (!lu3.isInvertible()) return std::nullopt;
  const Eigen::Matrix3d t = -lu3.inverse() * s2.transpose();
  const Eigen::Matrix3d m = s1 + s2 * t;
  Eigen::Matrix3d mc;  // C1^{-1} M with C1 = [0 0 2; 0 -1 0; 2 0 0]
  mc.row(0) = m.row(2) / 2.0;
  mc.row(1) = -m.row(1);
  mc.row(2) = m.row(0) / 2.0;
  Eigen::EigenSolver<Eigen::Matrix3d> es(mc);
  if (es.info() != Eigen::Success) return std::nullopt;
  Eigen::Vector3d a1 = Eigen::Vector3d::Zero();
  bool found = false;
  double best = 0.0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d v = es.eigenvectors().col(i).real();
    const double cond = 4.0 * v(0) * v(2) - v(1) * v(1);
    if (cond > 0.0 && (!found || cond > best)) {
      a1 = v;
      best = cond;
      found = true;
    }
  }
  if (!found) return std::nullopt;
  const Eigen::Vector3d a2 = t * a1;
  // Conic A x^2 + B xy + C y^2 + D x + E y + F = 0 in normalised coordinates.
  const double A = a1(0), B = a1(1), C = a1(2), D = a2(0), E = a2(1), F = a2(2);
  const double den = B * B - 4 * A * C;
  if (!(den < 0.0)) return std::nullopt;
  const double xc = (2 * C * D - B * E) / den;
  const double yc = (2 * A * E - B * D) / den;
  // Value of the conic at the centre, then the semi-axes from the quadratic form.
  const double fc = A * xc * xc + B * xc * yc + C * yc * yc + D * xc + E * yc + F;
  Eigen::Matrix2d q;
  q << A, B / 2, B / 2, C;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eq(q);
  const Eigen::Vector2d ev = eq.eigenvalues();
  const double s_a = -fc / ev(0), s_b = -fc / ev(1);
  if (!(s_a > 0.0) || !(s_b > 0.0)) return std::nullopt;
  Ellipse e;
  e.center_px = mean + scale * Eigen::Vector2d(xc, yc);
  // Eigenvalues ascending: the smaller eigenvalue gives the longer axis.
  e.semi_axis_a_px = scale * std::sqrt(s_a);
  e.semi_axis_b_px = scale * std::sqrt(s_b);
  Eigen::Vector2d axis = eq.eigenvectors().col(0);
  if (e.semi_axis_a_px < e.semi_axis_b_px) {  // the conic's sign flipped the order: a is the major axis
    std::swap(e.semi_axis_a_px, e.semi_axis_b_px);
    axis = eq.eigenvectors().col(1);
  }
  e.angle_rad = std::atan2(axis.y(), axis.x());
  if (!e.center_px.allFinite()) return std::nullopt;
  return e;
}

}  // namespace circlecal::locate_detail

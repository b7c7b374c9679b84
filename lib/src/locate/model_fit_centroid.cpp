// model_centroid's correction of the fitted centre to the area centroid.
#include "locate/model_fit_centroid.hpp"

#include "geometry/coverage.hpp"

namespace circlecal::model_fit_detail {

constexpr double kRelitMinSemiAxisPx = 11.0;
bool centroid_correction(const GrayImage& image, const Params& x, const Window& fit_window,
                         const std::vector<Span>& fit_spans, Eigen::Vector2d* delta) {
  const Eigen::Matrix2d A = matrix_of(x);
  const Eigen::Matrix2d M = A.inverse();
  const SymEigen e = sym_eigen(x[kS11], x[kS12], x[kS22]);
  const double sigma = sigma_of_t(x[kT]);
  const Kernel K = make_kernel(x[kT]);
  const double band = 0.5 + 2.5 * sigma + 0.01 * e.large;  // px either side of the boundary
  const double inner_u = std::max(0.0, 1.0 - band / e.small), outer_u = 1.0 + band / e.small;
  // A ring beyond the band must hold background only: a neighbour (on a tight, tilted
  // grid) whose blurred edge reached into the band would bias the moment.
  const double ring_u = outer_u + (2.0 + 1.5 * sigma) / e.small;
  const double cell_u = 0.7072 / e.small;  // a pixel's half-diagonal in the unit frame
  const Eigen::Vector2d c(x[kCx], x[kCy]);
  const int pad = static_cast<int>(std::ceil(band + 2.0 + 1.5 * sigma)) + K.radius + 2;
  const int x0 = static_cast<int>(std::floor(c.x() - A.row(0).norm())) - pad;
  const int x1 = static_cast<int>(std::ceil(c.x() + A.row(0).norm())) + pad;
  const int y0 = static_cast<int>(std::floor(c.y() - A.row(1).norm())) - pad;
  const int y1 = static_cast<int>(std::ceil(c.y() + A.row(1).norm())) + pad;
  if (x0 < 0 || y0 < 0 || x1 >= image.width || y1 >= image.height) return false;
  const int w = x1 - x0 + 1, h = y1 - y0 + 1;
  // Coverage, exact on the boundary cells only, then the separable blur.
  // u: each cell's radius in the ellipse's unit frame (1 on the boundary).
  std::vector<double> cov(static_cast<std::size_t>(w) * h), tmp(cov.size()), unit(cov.size());
  for (int y = y0; y <= y1; ++y)
    for (int xx = x0; xx <= x1; ++xx) {
      const std::size_t i = static_cast<std::size_t>(y - y0) * w + (xx - x0);
      const double u = unit[i] = (M * (Eigen::Vector2d(xx, y) - c)).norm();
      double v = 0.0;
      if (u < 1.0 - cell_u) v = 1.0;
      else if (u <= 1.0 + cell_u) v = coverage::ellipse_pixel_coverage(c, A, xx, y);
      cov[i] = v;
    }
  const int R = K.radius;
  for (int r = 0; r < h; ++r)
    for (int q = 0; q < w; ++q) {
      double sum = 0.0;
      for (int m = -R; m <= R; ++m) {
        const int qq = std::clamp(q + m, 0, w - 1);
        sum += K.w[m + R] * cov[static_cast<std::size_t>(r) * w + qq];
      }
      tmp[static_cast<std::size_t>(r) * w + q] = sum;
    }
  // The light, refitted (affine background and contrast, as in the fit) on the fit pixels
  // off the band only: the dot's interior and the background beyond the band. A dot that distortion
  // bends is not an ellipse; part of its bend (the odd harmonics of the boundary) looks like
  // a light gradient to the fit, which then takes it out of the band's residual. The
  // interior and the ring do not see the bend, so this light leaves it in the residual.
  const Light fitted(x, fit_window);
  const auto blurred_at = [&](int r, int q) {
    double sum = 0.0;
    for (int m = -R; m <= R; ++m) {
      const int rr = std::clamp(r + m, 0, h - 1);
      sum += K.w[m + R] * tmp[static_cast<std::size_t>(rr) * w + q];
    }
    return sum;
  };
  Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
  int interior = 0;
  for (const Span& sp : fit_spans) {
    for (int px = sp.x_begin; px < sp.x_end; ++px) {
      const double u = (M * (Eigen::Vector2d(px, sp.y) - c)).norm();
      if (u >= inner_u && u <= outer_u) continue;
      const int q = px - x0, r = sp.y - y0;
      const double B = q >= 0 && q < w && r >= 0 && r < h ? blurred_at(r, q) : 0.0;
      interior += u < inner_u;
      const double du = (px - fitted.cx) * fitted.inv_s, dv = (sp.y - fitted.cy) * fitted.inv_s;
      Eigen::Matrix<double, 6, 1> phi;
      phi << 1.0, B, du, dv, B * du, B * dv;
      N += phi * phi.transpose();
      rhs += phi * static_cast<double>(image.at(px, sp.y));
    }
  }
  Params relit = x;
  const Eigen::Matrix<double, 6, 1> l = N.ldlt().solve(rhs);
  // A narrow interior makes the contrast's slopes noise (they then cost more than the bend
  // they recover, which is small on small dots anyway): the fit's light is kept there.
  if (interior >= 30 && e.small >= kRelitMinSemiAxisPx && l.allFinite()) relit.segment<kNumLight>(kH) = l;
  const Light light(relit, fit_window);
  const double k = light.contrast(c.x(), c.y());
  if (!(std::abs(k) > 0.0)) return false;
  Eigen::Vector2d moment(0.0, 0.0);
  for (int r = 0; r < h; ++r)
    for (int q = 0; q < w; ++q) {
      const Eigen::Vector2d p(x0 + q, y0 + r);
      const double background = light.background(p.x(), p.y()), kp = light.contrast(p.x(), p.y());
      const double u = unit[static_cast<std::size_t>(r) * w + q];
      if (u > outer_u && u <= ring_u) {
        if (!(std::abs(image.at(x0 + q, y0 + r) - background) <= 0.1 * std::abs(k))) return false;  // a neighbour
        continue;
      }
      if (u < inner_u || u > outer_u) continue;
      // In units of the centre's contrast: the residual over the local contrast k(p).
      const double residual = (image.at(x0 + q, y0 + r) - (background + kp * blurred_at(r, q))) * (k / kp);
      if (!std::isfinite(residual) || std::abs(residual) > 0.25 * std::abs(k)) return false;  // clutter
      moment += (p - c) * residual;
    }
  *delta = moment / (k * kPi * e.large * e.small);
  return delta->allFinite();
}



}  // namespace circlecal::model_fit_detail

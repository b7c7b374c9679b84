// model_centroid's correction of the fitted centre to the area centroid.
#include "locate/model_fit_centroid.hpp"

#include "geometry/coverage.hpp"

#include <cmath>
#include <limits>

namespace circlecal::model_fit_detail {

constexpr double kRelitMinSemiAxisPx = 11.0;

namespace {

// The box of cells around the fitted ellipse: each cell's signed distance in pixels from the
// boundary (negative inside; to first order (u - 1) / |grad u|, u the radius in the ellipse's
// unit frame: exact for a circle) and the blurred coverage B = K ⊛ C. The coverage is exact
// on the boundary cells only (0 or 1 elsewhere, told apart by u), the blur separable with
// the box's edge replicated. Buffers are per thread (no allocation per dot).
struct CoverageBox {
  int x0 = 0, y0 = 0, w = 0, h = 0;
  std::vector<double> edge_px, blurred;
  std::size_t index(int px, int py) const { return static_cast<std::size_t>(py - y0) * w + (px - x0); }
};

// The kernel along each row of the w x h src, the edge replicated: the cells at least R from
// both ends as sums of the shifted row (a loop along the row, which vectorises), the others
// with the index clamped; each cell's sum over the taps in the same order either way.
void blur_rows(const double* src, double* dst, int w, int h, const Kernel& K) {
  const int R = K.radius;
  for (int r = 0; r < h; ++r) {
    const double* s = src + static_cast<std::size_t>(r) * w;
    double* d = dst + static_cast<std::size_t>(r) * w;
    const auto clamped = [&](int j) {
      double sum = 0.0;
      for (int m = -R; m <= R; ++m) sum += K.w[m + R] * s[std::clamp(j + m, 0, w - 1)];
      d[j] = sum;
    };
    for (int j = 0; j < std::min(R, w); ++j) clamped(j);
    if (w > 2 * R) {
      std::fill(d + R, d + w - R, 0.0);
      for (int m = -R; m <= R; ++m) {
        const double wm = K.w[m + R];
        for (int j = R; j < w - R; ++j) d[j] += wm * s[j + m];
      }
    }
    for (int j = std::max(R, w - R); j < w; ++j) clamped(j);
  }
}

// The kernel along each column, the edge replicated: each output row the sum of the rows
// r + m (clamped), along the row (vectorises); each cell's sum in the tap order.
void blur_columns(const double* src, double* dst, int w, int h, const Kernel& K) {
  const int R = K.radius;
  for (int r = 0; r < h; ++r) {
    double* d = dst + static_cast<std::size_t>(r) * w;
    std::fill(d, d + w, 0.0);
    for (int m = -R; m <= R; ++m) {
      const double wm = K.w[m + R];
      const double* s = src + static_cast<std::size_t>(std::clamp(r + m, 0, h - 1)) * w;
      for (int q = 0; q < w; ++q) d[q] += wm * s[q];
    }
  }
}

void blur_coverage(const Eigen::Vector2d& c, const Eigen::Matrix2d& A, const Kernel& K, double cell_u, CoverageBox* box) {
  const Eigen::Matrix2d M = A.inverse();
  const int w = box->w, h = box->h;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  thread_local std::vector<double> cov, tmp, u2row;
  if (cov.size() < n) cov.resize(n), tmp.resize(n);
  u2row.resize(static_cast<std::size_t>(w));
  box->edge_px.resize(n);
  box->blurred.resize(n);
  const double in2 = cell_u < 1.0 ? (1.0 - cell_u) * (1.0 - cell_u) : -1.0;
  const double out2 = (1.0 + cell_u) * (1.0 + cell_u);
  for (int r = 0; r < h; ++r) {
    const int y = box->y0 + r;
    // The unit-frame position along the row: q0 + q M e_x.
    const Eigen::Vector2d q0 = M * (Eigen::Vector2d(box->x0, y) - c);
    double* edge_row = box->edge_px.data() + static_cast<std::size_t>(r) * w;
    for (int q = 0; q < w; ++q) {
      const double ux = q0.x() + q * M(0, 0), uy = q0.y() + q * M(1, 0);
      u2row[q] = ux * ux + uy * uy;
      // grad u = M^T (ux, uy) / u, so (u - 1) / |grad u| = (u - 1) u / |M^T (ux, uy)|.
      const double u = std::sqrt(u2row[q]);
      const double gx = M(0, 0) * ux + M(1, 0) * uy, gy = M(0, 1) * ux + M(1, 1) * uy;
      edge_row[q] = u < 0.5 ? -std::numeric_limits<double>::infinity() : (u - 1.0) * u / std::sqrt(gx * gx + gy * gy);
    }
    for (int q = 0; q < w; ++q) {
      const std::size_t i = static_cast<std::size_t>(r) * w + q;
      const double u2 = u2row[q];
      double v = 0.0;
      if (u2 < in2) v = 1.0;
      else if (u2 <= out2) v = coverage::ellipse_pixel_coverage(c, A, box->x0 + q, y);
      cov[i] = v;
    }
  }
  blur_rows(cov.data(), tmp.data(), w, h, K);
  blur_columns(tmp.data(), box->blurred.data(), w, h, K);
}

// The light, refitted (affine background and contrast, as in the fit) by least squares on
// the fit pixels off the band (within band_px of the boundary): phi = (1, B, u, v, B u, B v). Per row v
// is constant, so the normal equations are assembled from per-row sums. *interior counts
// the pixels inside the dot beyond the band (its interior).
Eigen::Matrix<double, 6, 1> relit_light(const GrayImage& image, const std::vector<Span>& fit_spans,
                                        const CoverageBox& box, const Light& fitted, double band_px, int* interior) {
  Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
  *interior = 0;
  for (const Span& sp : fit_spans) {
    const float* row = image.pixels.data() + static_cast<std::size_t>(sp.y) * image.width;
    const bool row_in_box = sp.y >= box.y0 && sp.y < box.y0 + box.h;
    double s1 = 0, sb = 0, sbb = 0, su = 0, sbu = 0, sbbu = 0, suu = 0, sbuu = 0, sbbuu = 0;
    double si = 0, sib = 0, siu = 0, sibu = 0;
    // The sums without B (all a pixel outside the box, where B = 0, adds); du and I out.
    const auto add_light = [&](int px, double* du, double* I) {
      *du = (px - fitted.cx) * fitted.inv_s;
      *I = row[px];
      s1 += 1.0;
      su += *du;
      suu += *du * *du;
      si += *I;
      siu += *I * *du;
    };
    const auto outside = [&](int xa, int xb) {
      double du, I;
      for (int px = xa; px < xb; ++px) add_light(px, &du, &I);
    };
    const int bx0 = row_in_box ? std::clamp(box.x0, sp.x_begin, sp.x_end) : sp.x_end;
    const int bx1 = row_in_box ? std::clamp(box.x0 + box.w, bx0, sp.x_end) : sp.x_end;
    outside(sp.x_begin, bx0);
    for (int px = bx0; px < bx1; ++px) {
      const std::size_t i = box.index(px, sp.y);
      const double d = box.edge_px[i];
      if (std::abs(d) <= band_px) continue;
      *interior += d < -band_px;
      const double B = box.blurred[i];
      double du, I;
      add_light(px, &du, &I);
      sb += B;
      sbb += B * B;
      sbu += B * du;
      sbbu += B * B * du;
      sbuu += B * du * du;
      sbbuu += B * B * du * du;
      sib += I * B;
      sibu += I * B * du;
    }
    outside(bx1, sp.x_end);
    const double v = (sp.y - fitted.cy) * fitted.inv_s, v2 = v * v;
    const double n[6][6] = {{s1, sb, su, v * s1, sbu, v * sb},
                            {0, sbb, sbu, v * sb, sbbu, v * sbb},
                            {0, 0, suu, v * su, sbuu, v * sbu},
                            {0, 0, 0, v2 * s1, v * sbu, v2 * sb},
                            {0, 0, 0, 0, sbbuu, v * sbbu},
                            {0, 0, 0, 0, 0, v2 * sbb}};
    for (int a = 0; a < 6; ++a)
      for (int b = a; b < 6; ++b) N(a, b) += n[a][b];
    rhs += Eigen::Matrix<double, 6, 1>(si, sib, siu, v * si, sibu, v * sib);
  }
  N.triangularView<Eigen::StrictlyLower>() = N.transpose();
  return N.ldlt().solve(rhs);
}

}  // namespace

bool centroid_correction(const GrayImage& image, const Params& x, const Window& fit_window,
                         const std::vector<Span>& fit_spans, Eigen::Vector2d* delta) {
  const Eigen::Matrix2d A = matrix_of(x);
  const SymEigen e = sym_eigen(x[kS11], x[kS12], x[kS22]);
  const double sigma = sigma_of_t(x[kT]);
  const Kernel K = make_kernel(x[kT]);
  const double band = 0.5 + 2.5 * sigma + 0.01 * e.large;  // px either side of the boundary
  // A dot whose minor semi-axis is under 2.5 bands (a small dot, or a thin one seen at a
  // steep tilt) is nearly all band across: the band's residual then holds the whole dot's
  // profile mismatch, at the major axis' lever arm, and not the outline's bend.
  if (e.small < 2.5 * band) return false;
  // The band and the ring beyond it are measured in pixels from the boundary, so a thin
  // (tilted) ellipse's band is as wide along its major axis as along its minor one.
  // A ring beyond the band must hold background only: a neighbour (on a tight, tilted
  // grid) whose blurred edge reached into the band would bias the moment.
  const double ring = band + 2.0 + 1.5 * sigma;
  const double cell_u = 0.7072 / e.small;  // a pixel's half-diagonal in the unit frame
  const Eigen::Vector2d c(x[kCx], x[kCy]);
  const int pad = static_cast<int>(std::ceil(ring)) + K.radius + 2;
  const int x0 = static_cast<int>(std::floor(c.x() - A.row(0).norm())) - pad;
  const int x1 = static_cast<int>(std::ceil(c.x() + A.row(0).norm())) + pad;
  const int y0 = static_cast<int>(std::floor(c.y() - A.row(1).norm())) - pad;
  const int y1 = static_cast<int>(std::ceil(c.y() + A.row(1).norm())) + pad;
  if (x0 < 0 || y0 < 0 || x1 >= image.width || y1 >= image.height) return false;
  thread_local CoverageBox box;
  box.x0 = x0;
  box.y0 = y0;
  box.w = x1 - x0 + 1;
  box.h = y1 - y0 + 1;
  blur_coverage(c, A, K, cell_u, &box);
  // The light, refitted on the fit pixels off the band only: the dot's interior and the
  // background beyond the band. A dot that distortion bends is not an ellipse; part of its
  // bend (the odd harmonics of the boundary) looks like a light gradient to the fit, which
  // then takes it out of the band's residual. The interior and the ring do not see the
  // bend, so this light leaves it in the residual.
  const Light fitted(x, fit_window);
  int interior = 0;
  const Eigen::Matrix<double, 6, 1> l = relit_light(image, fit_spans, box, fitted, band, &interior);
  Params relit = x;
  // A narrow interior makes the contrast's slopes noise (they then cost more than the bend
  // they recover, which is small on small dots anyway): the fit's light is kept there.
  if (interior >= 30 && e.small >= kRelitMinSemiAxisPx && l.allFinite()) relit.segment<kNumLight>(kH) = l;
  const Light light(relit, fit_window);
  const double k = light.contrast(c.x(), c.y());
  if (!(std::abs(k) > 0.0)) return false;
  Eigen::Vector2d moment(0.0, 0.0);
  for (int r = 0; r < box.h; ++r) {
    const int py = y0 + r;
    const float* row = image.pixels.data() + static_cast<std::size_t>(py) * image.width;
    for (int q = 0; q < box.w; ++q) {
      const int px = x0 + q;
      const std::size_t i = static_cast<std::size_t>(r) * box.w + q;
      const double d = box.edge_px[i];
      if (d < -band || d > ring) continue;
      const double background = light.background(px, py);
      if (d > band) {
        if (!(std::abs(row[px] - background) <= 0.1 * std::abs(k))) return false;  // a neighbour
        continue;
      }
      // In units of the centre's contrast: the residual over the local contrast k(p).
      const double kp = light.contrast(px, py);
      const double residual = (row[px] - (background + kp * box.blurred[i])) * (k / kp);
      if (!std::isfinite(residual) || std::abs(residual) > 0.25 * std::abs(k)) return false;  // clutter
      moment += Eigen::Vector2d(px - c.x(), py - c.y()) * residual;
    }
  }
  *delta = moment / (k * kPi * e.large * e.small);
  return delta->allFinite();
}

}  // namespace circlecal::model_fit_detail

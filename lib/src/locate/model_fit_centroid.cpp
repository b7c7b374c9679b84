// model_centroid's correction of the fitted centre to the area centroid.
#include "locate/model_fit_centroid.hpp"

#include "geometry/coverage.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

namespace circlecal::model_fit_detail {

constexpr double kRelitMinSemiAxisPx = 11.0;

namespace {

// The box of cells around the fitted ellipse: each cell's signed distance in pixels from the
// boundary (negative inside; to first order (u - 1) / |grad u|, u the radius in the ellipse's
// unit frame: exact for a circle) and the blurred coverage B = K ⊛ C. The coverage is exact
// on the boundary cells only (0 or 1 elsewhere, told apart by u), the blur separable with
// the box's edge replicated. Buffers are per thread (no allocation per dot).
//
// Only the cells near the boundary are computed: per row, the chord [lo, hi) of u <= u_out
// minus the chord [ia, ib) of u < u_in, with u_out, u_in = 1 +- reach / (minor semi-axis).
// A cell beyond u_out is at least `reach` px from the boundary (the unit frame stretches
// pixel distances by at most 1 / minor semi-axis), so its signed distance exceeds the ring
// and every cell within the kernel's reach is outside: B = 0 there. Inside u_in, likewise,
// B is the kernel's sum over whole cells (`inner_blurred`, the same sums in the same order
// as a computed cell's) and the distance is below -band. The chords are rounded outwards
// by a cell, so the computed cells are a superset of those that need it.
struct RowCells {
  int lo = 0, ia = 0, ib = 0, hi = 0;  // box columns, lo <= ia <= ib <= hi
};

struct CoverageBox {
  int x0 = 0, y0 = 0, w = 0, h = 0;
  std::vector<RowCells> rows;
  double inner_blurred = 0.0;
  std::vector<double> edge_px, blurred;  // valid on the computed cells only
  std::size_t index(int px, int py) const { return static_cast<std::size_t>(py - y0) * w + (px - x0); }
};

// The cells q of a row with |q0 + q m|^2 <= U^2 (strictly below when inner), widened
// (outer) or narrowed (inner) by one cell, within [0, w).
std::pair<int, int> chord(const Eigen::Vector2d& q0, const Eigen::Vector2d& m, double U, bool inner, int w) {
  double qa, qb;
  if (!(U > 0.0) || !chord_roots(q0, m, U, &qa, &qb)) return {0, 0};
  const double fa = inner ? std::ceil(qa) + 1.0 : std::floor(qa) - 1.0;
  const double fb = inner ? std::floor(qb) : std::ceil(qb) + 2.0;  // exclusive
  const int ia = static_cast<int>(std::clamp(fa, 0.0, static_cast<double>(w)));
  const int ib = static_cast<int>(std::clamp(fb, 0.0, static_cast<double>(w)));
  return ia < ib ? std::pair<int, int>{ia, ib} : std::pair<int, int>{0, 0};
}

// Every sum of the kernel here takes its taps in one order: the centre tap, then m = 1..R
// with the even kernel's taps +-m folded, w_m (s[-m] + s[+m]).
// The kernel's sum at cell j of row s (w cells), the index clamped to the row.
double blur_at(const double* s, int j, int w, const Kernel& K) {
  const int R = K.radius;
  double sum = K.w[R] * s[j];
  for (int m = 1; m <= R; ++m) sum += K.w[m + R] * (s[std::max(j - m, 0)] + s[std::min(j + m, w - 1)]);
  return sum;
}

// The kernel along the row for the cells [ja, jb): away from the row's ends as sums of the
// shifted row (a loop that vectorises), near them clamped.
void blur_row_range(const double* s, double* d, int w, int ja, int jb, const Kernel& K) {
  const int R = K.radius;
  const int ma = std::clamp(R, ja, jb), mb = std::clamp(w - R, ma, jb);
  for (int j = ja; j < ma; ++j) d[j] = blur_at(s, j, w, K);
  for (int j = ma; j < mb; ++j) d[j] = K.w[R] * s[j];
  for (int m = 1; m <= R; ++m) {
    const double wm = K.w[m + R];
    for (int j = ma; j < mb; ++j) d[j] += wm * (s[j - m] + s[j + m]);
  }
  for (int j = mb; j < jb; ++j) d[j] = blur_at(s, j, w, K);
}

// The cells of row `rc` that are computed, as at most two ranges [a, b) of box columns.
int computed_ranges(const RowCells& rc, int pad, int w, std::array<std::pair<int, int>, 2>* out) {
  const int lo = std::max(0, rc.lo - pad), hi = std::min(w, rc.hi + pad);
  if (lo >= hi) return 0;
  const int ia = rc.ia + pad, ib = rc.ib - pad;
  if (rc.ia >= rc.ib || ia >= ib) {
    (*out)[0] = {lo, hi};
    return 1;
  }
  (*out)[0] = {lo, ia};
  (*out)[1] = {ib, hi};
  return 2;
}

void blur_coverage(const Eigen::Vector2d& c, const Eigen::Matrix2d& A, const Kernel& K, double cell_u, double reach_u,
                   CoverageBox* box) {
  const Eigen::Matrix2d M = A.inverse();
  const int w = box->w, h = box->h, R = K.radius;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  thread_local std::vector<double> cov, tmp;
  cov.resize(static_cast<std::size_t>(w));
  if (tmp.size() < n) tmp.resize(n);
  box->edge_px.resize(n);
  box->blurred.resize(n);
  box->rows.resize(static_cast<std::size_t>(h));
  // A whole cell's row sum and column sum, in the order blur_row_range and the column
  // pass take them.
  double row_sum = K.w[R] * 1.0;
  for (int m = 1; m <= R; ++m) row_sum += K.w[m + R] * (1.0 + 1.0);
  double inner = K.w[R] * row_sum;
  for (int m = 1; m <= R; ++m) inner += K.w[m + R] * (row_sum + row_sum);
  box->inner_blurred = inner;
  const double in2 = cell_u < 1.0 ? (1.0 - cell_u) * (1.0 - cell_u) : -1.0;
  const double out2 = (1.0 + cell_u) * (1.0 + cell_u);
  const Eigen::Vector2d mx = M.col(0);
  const double rho = coverage::detail::mapped_pixel_radius(M);
  for (int r = 0; r < h; ++r) {
    const int y = box->y0 + r;
    // The unit-frame position along the row: q0 + q M e_x.
    const Eigen::Vector2d q0 = M * (Eigen::Vector2d(box->x0, y) - c);
    RowCells& rc = box->rows[static_cast<std::size_t>(r)];
    const auto [lo, hi] = chord(q0, mx, 1.0 + reach_u, false, w);
    const auto [ia0, ib0] = chord(q0, mx, 1.0 - reach_u, true, w);
    rc.lo = lo;
    rc.hi = hi;
    rc.ia = ia0 < ib0 ? std::clamp(ia0, lo, hi) : lo;
    rc.ib = ia0 < ib0 ? std::clamp(ib0, rc.ia, hi) : lo;
    double* edge_row = box->edge_px.data() + static_cast<std::size_t>(r) * w;
    std::fill(cov.begin() + std::max(0, lo - 2 * R), cov.begin() + lo, 0.0);
    std::fill(cov.begin() + rc.ia, cov.begin() + rc.ib, 1.0);
    std::fill(cov.begin() + hi, cov.begin() + std::min(w, hi + 2 * R), 0.0);
    std::array<std::pair<int, int>, 2> cells;
    const int nc = computed_ranges(rc, 0, w, &cells);
    for (int k = 0; k < nc; ++k) {
      for (int q = cells[k].first; q < cells[k].second; ++q) {
        const double ux = q0.x() + q * M(0, 0), uy = q0.y() + q * M(1, 0);
        const double u2 = ux * ux + uy * uy;
        // grad u = M^T (ux, uy) / u, so (u - 1) / |grad u| = (u - 1) u / |M^T (ux, uy)|.
        const double u = std::sqrt(u2);
        const double gx = M(0, 0) * ux + M(1, 0) * uy, gy = M(0, 1) * ux + M(1, 1) * uy;
        edge_row[q] = u < 0.5 ? -std::numeric_limits<double>::infinity() : (u - 1.0) * u / std::sqrt(gx * gx + gy * gy);
        double v = 0.0;
        if (u2 < in2) v = 1.0;
        else if (u2 <= out2) v = coverage::detail::mapped_pixel_coverage(M * (Eigen::Vector2d(box->x0 + q, y) - c), M, A, rho);
        cov[static_cast<std::size_t>(q)] = v;
      }
    }
    // The row pass: computed within R of the computed cells, constant elsewhere.
    double* t = tmp.data() + static_cast<std::size_t>(r) * w;
    std::array<std::pair<int, int>, 2> sums;
    const int ns = computed_ranges(rc, R, w, &sums);
    int done = 0;
    for (int k = 0; k < ns; ++k) {
      std::fill(t + done, t + sums[k].first, k == 0 ? 0.0 : row_sum);
      blur_row_range(cov.data(), t, w, sums[k].first, sums[k].second, K);
      done = sums[k].second;
    }
    std::fill(t + done, t + w, 0.0);
  }
  // The column pass on the computed cells, the rows clamped to the box.
  for (int r = 0; r < h; ++r) {
    double* d = box->blurred.data() + static_cast<std::size_t>(r) * w;
    std::array<std::pair<int, int>, 2> cells;
    const int nc = computed_ranges(box->rows[static_cast<std::size_t>(r)], 0, w, &cells);
    for (int k = 0; k < nc; ++k) {
      const int qa = cells[k].first, qb = cells[k].second;
      const double* mid = tmp.data() + static_cast<std::size_t>(r) * w;
      for (int q = qa; q < qb; ++q) d[q] = K.w[R] * mid[q];
      for (int m = 1; m <= R; ++m) {
        const double wm = K.w[m + R];
        const double* lo = tmp.data() + static_cast<std::size_t>(std::max(r - m, 0)) * w;
        const double* hi = tmp.data() + static_cast<std::size_t>(std::min(r + m, h - 1)) * w;
        for (int q = qa; q < qb; ++q) d[q] += wm * (lo[q] + hi[q]);
      }
    }
  }
}

// The light, refitted (affine background and contrast, as in the fit) by least squares on
// the fit pixels off the band (within band_px of the boundary): phi = (1, B, u, v, B u, B v).
// Per row v is constant, so the normal equations are assembled from per-row sums: those
// of the runs where B is constant (0 outside the box and beyond the outer chord, the
// kernel's whole-cell sum inside the inner one) from the row sums, the computed cells'
// one by one. *interior counts the pixels inside the dot beyond the band (its interior).
Eigen::Matrix<double, 6, 1> relit_light(const GrayImage& image, const std::vector<Span>& fit_spans,
                                        const CoverageBox& box, const RowSums& sums, double band_px, int* interior) {
  Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
  const Window& win = sums.win;
  *interior = 0;
  for (const Span& sp : fit_spans) {
    const float* row = image.pixels.data() + static_cast<std::size_t>(sp.y) * image.width;
    const bool row_in_box = sp.y >= box.y0 && sp.y < box.y0 + box.h;
    double s1 = 0, sb = 0, sbb = 0, su = 0, sbu = 0, sbbu = 0, suu = 0, sbuu = 0, sbbuu = 0;
    double si = 0, sib = 0, siu = 0, sibu = 0;
    // Pixels of blurred coverage B, by their sums (a run of the span's, or one cell).
    const auto add = [&](const RowSums::Run& r, double B) {
      s1 += r.n;
      su += r.su;
      suu += r.suu;
      si += r.si;
      siu += r.siu;
      if (B == 0.0) return;
      sb += B * r.n;
      sbb += B * B * r.n;
      sbu += B * r.su;
      sbbu += B * B * r.su;
      sbuu += B * r.suu;
      sbbuu += B * B * r.suu;
      sib += B * r.si;
      sibu += B * r.siu;
    };
    // The pixels [xa, xb) of the span, all of blurred coverage B.
    const auto constant = [&](int xa, int xb, double B) {
      if (xb > xa) add(sums.run(sp.y, xa, xb - xa), B);
    };
    const int bx0 = row_in_box ? std::clamp(box.x0, sp.x_begin, sp.x_end) : sp.x_end;
    const int bx1 = row_in_box ? std::clamp(box.x0 + box.w, bx0, sp.x_end) : sp.x_end;
    constant(sp.x_begin, bx0, 0.0);
    if (bx0 < bx1) {
      const RowCells& rc = box.rows[static_cast<std::size_t>(sp.y - box.y0)];
      const int lo = box.x0 + rc.lo, ia = box.x0 + rc.ia, ib = box.x0 + rc.ib, hi = box.x0 + rc.hi;
      // A computed cell off the band, with its blurred coverage B.
      const auto computed = [&](int xa, int xb) {
        for (int px = std::max(xa, bx0); px < std::min(xb, bx1); ++px) {
          const std::size_t i = box.index(px, sp.y);
          const double d = box.edge_px[i];
          if (std::abs(d) <= band_px) continue;
          *interior += d < -band_px;
          const double du = (px - win.cx) * sums.inv_s, I = row[px];
          add({1.0, du, du * du, I, I * du, I * I}, box.blurred[i]);
        }
      };
      constant(bx0, std::clamp(lo, bx0, bx1), 0.0);
      computed(lo, ia);
      const int ja = std::max(ia, bx0), jb = std::min(ib, bx1);
      if (ja < jb) *interior += jb - ja;
      constant(ja, jb, box.inner_blurred);
      computed(ib, hi);
      constant(std::clamp(hi, bx0, bx1), bx1, 0.0);
    }
    constant(bx1, sp.x_end, 0.0);
    const double v = (sp.y - win.cy) * sums.inv_s, v2 = v * v;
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

bool centroid_correction(const GrayImage& image, const Params& x, const RowSums& sums,
                         const std::vector<Span>& fit_spans, Eigen::Vector2d* delta) {
  const Window& fit_window = sums.win;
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
  // Cells this far (px) from the boundary are beyond the ring or inside the band's inner
  // edge, and beyond the kernel's reach of a boundary cell.
  const double reach = std::max({ring, band, std::sqrt(2.0) * K.radius + 0.7072}) + 1.0;
  blur_coverage(c, A, K, cell_u, reach / e.small, &box);
  // The light, refitted on the fit pixels off the band only: the dot's interior and the
  // background beyond the band. A dot that distortion bends is not an ellipse; part of its
  // bend (the odd harmonics of the boundary) looks like a light gradient to the fit, which
  // then takes it out of the band's residual. The interior and the ring do not see the
  // bend, so this light leaves it in the residual.
  int interior = 0;
  const Eigen::Matrix<double, 6, 1> l = relit_light(image, fit_spans, box, sums, band, &interior);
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
    std::array<std::pair<int, int>, 2> cells;
    const int nc = computed_ranges(box.rows[static_cast<std::size_t>(r)], 0, box.w, &cells);
    for (int kc = 0; kc < nc; ++kc) {
      for (int q = cells[kc].first; q < cells[kc].second; ++q) {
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
  }
  *delta = moment / (k * kPi * e.large * e.small);
  return delta->allFinite();
}

}  // namespace circlecal::model_fit_detail

// "model_fit": least-squares fit of the exact area-sampled, blurred ellipse model
//
//   I(p) = h + k * B(p),   B = K_t ⊛ C,   C(p) = coverage(c, A; pixel p)
//
// over the pixels of a window around the dot. C is the exact fraction of pixel p covered by
// the ellipse (geometry/ellipse_coverage.cpp, with analytic derivatives). The ellipse is the
// unit disk mapped by the symmetric positive-definite A = [[s11, s12], [s12, s22]] and
// shifted by c: no angle, so the parametrisation is smooth through the circle, and every
// ellipse has exactly one such A (polar decomposition).
//
// Blur. K_t is the separable, normalised, sampled Gaussian  w_m ∝ t^(m²) = exp(-m²/(2σ²)),
// t = exp(-1/(2σ²)), applied to the area-sampled image: PSF ⊛ pixel box ⊛ ellipse in the
// form a discrete Gaussian blur produces (cv::GaussianBlur; render_disk's blur_sigma_px and
// gaussian_blur), so the model is exact for those images. A physical lens blurs before the
// pixels integrate (continuous Gaussian ⊛ box ⊛ ellipse); that image differs from the
// sampled-kernel one by ~1% of the contrast at σ = 1 px and ~7% at 0.5 px (the kinks of the
// pixel-box ramp alias), which leaves this model ~3e-3 px of centre error at σ = 0.5 px,
// ~1e-3 at 1 px and ~1e-4 at 2 px (r = 20; the sharp model: 0.010 / 0.045 / 0.12 px).
// The 8th parameter is t, not σ: the model is analytic in t, and at t = 0 (sharp) the
// t-derivative of the kernel is [1, -2, 1], not zero as the σ-derivative is (σ = 0 is a
// flat, singular boundary in σ). t may go slightly negative (a mild sharpening halo, as
// in-camera sharpening makes), so a sharp image is an interior point: the fit stays regular
// there and costs the centre no precision (centre and t are uncorrelated by symmetry).
// Reported σ is 0 for t <= 0; below ~0.4 px (neighbour taps < 4%) it is not resolvable.
// Kernel taps below e^-11.5 (~1e-5) of the centre tap are dropped.
//
// Parameters (cx, cy, s11, s12, s22, t, h, k); Levenberg-Marquardt on the 8x8 normal
// equations (Eigen), see Model and levenberg_marquardt: per evaluation, the exact coverage
// and its 5 geometry derivatives on the boundary band (whole rows split analytically into
// outside / band / inside runs), the kernel's row and column passes restricted to the cells
// within its radius of the band, an exact gradient J^T r (by the adjoint for the geometry),
// and J^T J only when it needs refreshing. Pixels whose model value is exactly 0 or 1 only
// contribute to h and k. For white Gaussian noise the least-squares fit of the exact model
// is the maximum-likelihood estimate, which reaches the Cramér-Rao bound.
//
// Start (robust to a hint radius 0.6x..1.6x off and a centre ~0.3 radius off): Otsu's
// threshold of a search window of 1.3 hint radii + 4 px around the hint, the 4-connected
// component of dot-class pixels nearest the hint (the window grows 1.5x while the component
// touches its edge), greys from around / inside that component (median of the background
// class, upper quartile of the dot's contrast), re-threshold at mid-grey; the grey-weighted
// area moments within 2 px of the component's binary-moment ellipse give the ellipse, and
// the grey-level "edge width" Σ w(1-w) over its boundary band gives the blur (an erf edge
// of width σ_e has ∫ w(1-w) = σ_e / √π per unit length, σ_e² = σ² + 1/12 with the box).
//
// Fit pixels: the disc of radius max(window_scale·√(ab) + 2 + 2σ, a + 3 + 3σ) around the
// start centre, clipped to the image (touches_border if less than the dot, its blur and 2 px
// remain), minus "clutter": pixels well outside the ellipse that belong to something else
// (neighbouring dots, the board's edge), see build_mask. LocateResult::edge_points is the
// number of fit pixels whose model value is neither 0 nor 1; psf_sigma_px the fitted σ.

#include "locate/locators.hpp"
#include "locate/common.hpp"
#include "geometry/coverage.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace circlecal {

namespace {

constexpr double kPi = 3.14159265358979323846;

constexpr int kNumParams = 12;
using Params = Eigen::Matrix<double, kNumParams, 1>;
using ParamMatrix = Eigen::Matrix<double, kNumParams, kNumParams>;

// Geometry (centre, A), blur t, then the light: background h and contrast k at the fit
// disc's centre, and their slopes per disc radius along x and y (see Illumination).
enum Param { kCx = 0, kCy, kS11, kS12, kS22, kT, kH, kK, kHx, kHy, kKx, kKy };
constexpr int kNumShape = 6;  // geometry and blur: the parameters with convergence tolerances
constexpr int kNumLight = 6;  // h, k, hx, hy, kx, ky

// ---------------------------------------------------------------------------------------
// Geometry helpers.

Eigen::Matrix2d matrix_of(const Params& x) {
  Eigen::Matrix2d A;
  A << x[kS11], x[kS12], x[kS12], x[kS22];
  return A;
}

// Eigen-decomposition of the symmetric [[p, q], [q, s]]: eigenvalues large >= small and the
// angle of the large one's eigenvector from +x towards +y, in (-pi/2, pi/2]; 0 for p = s, q = 0.
struct SymEigen {
  double large = 0.0;
  double small = 0.0;
  double angle = 0.0;
};

SymEigen sym_eigen(double p, double q, double s) {
  SymEigen e;
  const double m = 0.5 * (p + s);
  const double d = std::hypot(0.5 * (p - s), q);
  e.large = m + d;
  const double det = p * s - q * q;
  e.small = e.large > 0.0 ? det / e.large : m - d;  // det / large: no cancellation
  e.angle = 0.5 * std::atan2(2.0 * q, p - s);
  if (e.angle <= -0.5 * kPi) e.angle += kPi;
  return e;
}

bool spd(const Params& x) {
  return x.allFinite() && x[kS11] > 0.0 && x[kS22] > 0.0 && x[kS11] * x[kS22] - x[kS12] * x[kS12] > 0.0;
}

// Symmetric A with semi-axes a, b, the first at `angle`.
void set_axes(double a, double b, double angle, Params* x) {
  const double cs = std::cos(angle), sn = std::sin(angle);
  (*x)[kS11] = a * cs * cs + b * sn * sn;
  (*x)[kS12] = (a - b) * cs * sn;
  (*x)[kS22] = a * sn * sn + b * cs * cs;
}

// floor / ceil of v clamped to [lo, hi] (v may be huge or NaN while a fit runs away).
int clamped_floor(double v, int lo, int hi) {
  if (!(v > lo)) return lo;
  if (!(v < hi)) return hi;
  return static_cast<int>(std::floor(v));
}
int clamped_ceil(double v, int lo, int hi) {
  if (!(v > lo)) return lo;
  if (!(v < hi)) return hi;
  return static_cast<int>(std::ceil(v));
}

// ---------------------------------------------------------------------------------------
// The blur kernel: w_m = t^(m²) / Z for |m| <= R, and dw_m / dt.

constexpr double kTMin = -0.15;    // lower bound of t (mild sharpening)
constexpr double kTailLog = 11.5;  // taps below exp(-kTailLog) of the centre tap are dropped
constexpr int kMaxRadius = 48;

double t_of_sigma(double sigma) { return sigma > 0.05 ? std::exp(-0.5 / (sigma * sigma)) : 0.0; }
double sigma_of_t(double t) { return t > 0.0 && t < 1.0 ? std::sqrt(-0.5 / std::log(t)) : 0.0; }

struct Kernel {
  int radius = 1;
  std::array<double, 2 * kMaxRadius + 1> w{};   // index m + radius
  std::array<double, 2 * kMaxRadius + 1> dw{};  // d w / dt
  double variance() const {
    double v = 0.0;
    for (int m = -radius; m <= radius; ++m) v += static_cast<double>(m) * m * w[m + radius];
    return v;
  }
};

Kernel make_kernel(double t) {
  Kernel K;
  const double at = std::abs(t);
  if (at > 1e-12) {
    const double r = std::ceil(std::sqrt(kTailLog / -std::log(std::min(at, 0.999999)))) - 1.0;
    K.radius = static_cast<int>(std::clamp(r, 1.0, static_cast<double>(kMaxRadius)));
  }
  const int R = K.radius;
  double z = 0.0, dz = 0.0;
  for (int m = -R; m <= R; ++m) {
    const int e = m * m;
    const double v = e == 0 ? 1.0 : std::pow(t, e);
    const double d = e == 0 ? 0.0 : e * std::pow(t, e - 1);
    K.w[m + R] = v;
    K.dw[m + R] = d;
    z += v;
    dz += d;
  }
  for (int i = 0; i <= 2 * R; ++i) {
    K.w[i] /= z;
    K.dw[i] = (K.dw[i] - K.w[i] * dz) / z;
  }
  return K;
}

// ---------------------------------------------------------------------------------------
// Fit pixels.

// A run of fit pixels in row y.
struct Span {
  int y = 0;
  int x_begin = 0;
  int x_end = 0;  // exclusive
};

// The square window and the disc of fit pixels inscribed in it.
struct Window {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // inclusive square
  double cx = 0.0, cy = 0.0;             // disc centre
  double radius = 0.0;                   // disc radius
  int side() const { return x1 - x0 + 1; }
  std::size_t size() const { return static_cast<std::size_t>(side()) * static_cast<std::size_t>(y1 - y0 + 1); }
};

// Runs of disc pixels, skipping those flagged in `excluded` (square-sized, row-major).
std::vector<Span> disc_spans(const Window& w, const std::vector<std::uint8_t>* excluded) {
  std::vector<Span> spans;
  const int side = w.side();
  const double r2 = w.radius * w.radius;
  for (int y = w.y0; y <= w.y1; ++y) {
    const double dy = y - w.cy;
    const double rem = r2 - dy * dy;
    if (rem < 0.0) continue;
    const double wx = std::sqrt(rem);
    const int xa = std::max(w.x0, static_cast<int>(std::ceil(w.cx - wx)));
    const int xb = std::min(w.x1, static_cast<int>(std::floor(w.cx + wx)));
    if (!excluded) {
      if (xb >= xa) spans.push_back({y, xa, xb + 1});
      continue;
    }
    const std::uint8_t* row = excluded->data() + static_cast<std::size_t>(y - w.y0) * side;
    int x = xa;
    while (x <= xb) {
      while (x <= xb && row[x - w.x0]) ++x;
      const int begin = x;
      while (x <= xb && !row[x - w.x0]) ++x;
      if (x > begin) spans.push_back({y, begin, x});
    }
  }
  return spans;
}

// The fitted light at a pixel: background h(p) and contrast k(p), affine over the fit disc
// of `w` (see Model::evaluate).
struct Light {
  double h = 0.0, k = 0.0, hx = 0.0, hy = 0.0, kx = 0.0, ky = 0.0;
  double cx = 0.0, cy = 0.0, inv_s = 1.0;
  Light(const Params& x, const Window& w)
      : h(x[kH]), k(x[kK]), hx(x[kHx]), hy(x[kHy]), kx(x[kKx]), ky(x[kKy]), cx(w.cx), cy(w.cy),
        inv_s(w.radius > 0.0 ? 1.0 / w.radius : 1.0) {}
  double background(double px, double py) const { return h + (hx * (px - cx) + hy * (py - cy)) * inv_s; }
  double contrast(double px, double py) const { return k + (kx * (px - cx) + ky * (py - cy)) * inv_s; }
};

// ---------------------------------------------------------------------------------------
// The model and its normal equations.

struct Evaluation {
  double cost = 0.0;
  bool has_normal = false;  // H computed (a "full" evaluation)
  ParamMatrix H = ParamMatrix::Zero();    // J^T J
  Params g = Params::Zero();    // J^T r, exact in every evaluation
  int boundary_pixels = 0;
};

// Runs of grid cells per grid row: row r's runs are runs[off[r] .. off[r + 1]), sorted and
// disjoint, [a, b) in grid columns.
struct Run {
  int a = 0, b = 0;
};
struct RowRuns {
  std::vector<Run> runs;
  std::vector<int> off;
  std::vector<int> lo, hi;  // hull of each row's runs (lo >= hi: none)
  void reset(int rows) {
    runs.clear();
    off.assign(1, 0);
    lo.clear();
    hi.clear();
    off.reserve(static_cast<std::size_t>(rows) + 1);
  }
  void end_row() {
    const int begin = off.back();
    const int end = static_cast<int>(runs.size());
    off.push_back(end);
    lo.push_back(end > begin ? runs[begin].a : 0);
    hi.push_back(end > begin ? runs[end - 1].b : 0);
  }
  // Appends [a, b) (clipped to [min, max)) to the current row, merging with its last run.
  void add(int a, int b, int min, int max) {
    a = std::max(a, min);
    b = std::min(b, max);
    if (a >= b) return;
    if (static_cast<int>(runs.size()) > off.back() && runs.back().b >= a) {
      runs.back().b = std::max(runs.back().b, b);
    } else {
      runs.push_back({a, b});
    }
  }
};

// out (rows [0, y_end - y_begin) for grid rows [y_begin, y_end)): the union over rows
// [y - R, y + R] of in's runs, from per-column cover counts.
void window_union(const RowRuns& in, int R, int y_begin, int y_end, int width, std::vector<int>* count,
                  RowRuns* out) {
  const int rows = static_cast<int>(in.off.size()) - 1;
  count->assign(static_cast<std::size_t>(width), 0);
  int* cnt = count->data();
  const auto add_row = [&](int r, int d) {
    if (r < 0 || r >= rows) return;
    for (int k = in.off[r]; k < in.off[r + 1]; ++k) {
      for (int x = in.runs[k].a; x < in.runs[k].b; ++x) cnt[x] += d;
    }
  };
  out->reset(y_end - y_begin);
  for (int r = y_begin - R; r < y_begin + R; ++r) add_row(r, 1);
  for (int y = y_begin; y < y_end; ++y) {
    add_row(y + R, 1);
    int lo = width, hi = 0;
    for (int r = std::max(0, y - R); r <= std::min(rows - 1, y + R); ++r) {
      if (in.lo[r] < in.hi[r]) {
        lo = std::min(lo, in.lo[r]);
        hi = std::max(hi, in.hi[r]);
      }
    }
    int x = lo;
    while (x < hi) {
      while (x < hi && cnt[x] == 0) ++x;
      const int a = x;
      while (x < hi && cnt[x] > 0) ++x;
      if (x > a) out->runs.push_back({a, x});
    }
    out->end_row();
    add_row(y - R, -1);
  }
}

// Model images on a grid around the ellipse, and the normal equations over the fit pixels.
//
// The gradient g = J^T r is exact in every evaluation, computed by the adjoint for the five
// geometry parameters: with J_i = k K ⊛ ∂C/∂θ_i (K symmetric),
//   g_i = Σ_p J_i(p) r(p) = k Σ_q ∂C/∂θ_i(q) (K ⊛ r)(q),
// where ∂C/∂θ_i is non-zero on the boundary band only, so K ⊛ r is needed there only. The
// Jacobian columns themselves (five more convolved channels, and J^T J) are only computed
// in a "full" evaluation, for H. H need not be exact: Levenberg-Marquardt with an exact
// gradient converges to the exact minimum, so the fit re-uses H while its steps are small
// (see levenberg_marquardt), and H is computed in float with the kernel cut at 3σ.
//
// Everything runs on runs of cells per row: the band (from the row's intersection with the
// two bounding ellipses, no per-cell tests), the row-pass cells (band dilated by R along
// the row), the output cells (those dilated by R along the column), the adjoint's cells.
class Model {
 public:
  // Per-thread instances re-use their buffers across calls; bind() before evaluating.
  void bind(const GrayImage* image, const Window& window) {
    image_ = image;
    win_ = window;
  }
  void evaluate(const std::vector<Span>& spans, const Params& x, bool full, Evaluation* ev);

 private:
  void resize(std::size_t n) {
    // Give back what one big dot took (a buffer over 4x and 16 MB beyond the need).
    if (C_.size() > 4 * n && C_.size() > (std::size_t{1} << 18)) {
      C_ = T0_ = T1_ = Rg_ = U_ = std::vector<double>();
      for (auto& v : TJ_) v = std::vector<float>();
    }
    if (C_.size() >= n) return;
    C_.resize(n);
    T0_.resize(n);
    T1_.resize(n, 0.0);
    Rg_.resize(n, 0.0);
    U_.resize(n);
    for (auto& v : TJ_) v.resize(n, 0.0f);
  }

  const GrayImage* image_ = nullptr;
  Window win_;
  // Grid buffers, row-major gw x gh (60 bytes a cell), reused across evaluations. T1_, TJ_
  // and Rg_ are zero outside the cells an evaluation writes, which it resets before
  // returning.
  std::vector<double> C_, T0_, T1_, Rg_, U_;
  std::array<std::vector<float>, 5> TJ_;  // Jacobian channels after the row pass (full)
  // The band cells (grid indices, in row order) and their coverage derivatives.
  std::vector<std::size_t> band_cells_;
  std::array<std::vector<float>, 5> dC_;  // float: they feed H (~1e-5 suffices) and g (~1e-7)
  std::vector<int> band_row_;             // band cells of grid row r: [band_row_[r], band_row_[r + 1])
  std::array<std::vector<float>, kNumParams> J_;  // Jacobian rows of the fit cells (full)
  std::vector<double> o0_, o1_;                   // one output run of the column pass
  RowRuns band_, tact_, oact_, inner_, uact_;
  std::vector<int> count_;
  std::vector<Run> fit_runs_;  // grid index ranges [a, b) of the fit cells written to Rg_
};

void Model::evaluate(const std::vector<Span>& spans, const Params& x, bool full, Evaluation* ev) {
  const Eigen::Matrix2d A = matrix_of(x);
  const Eigen::Matrix2d M = A.inverse();
  const Eigen::Vector2d c(x[kCx], x[kCy]);
  const double h = x[kH];
  const double k = x[kK];
  const Kernel K = make_kernel(x[kT]);
  const int R = K.radius;
  // The Jacobian channels (H only) use the kernel cut at 3σ: it holds 99.7% of the weight.
  const int RH = std::min(R, std::max(1, static_cast<int>(std::ceil(3.0 * sigma_of_t(x[kT])))));

  // Output region: the window ∩ the ellipse's bounding box dilated by 1 + R (elsewhere in
  // the window B = 0). The grid is the output region dilated by R.
  const double ex = std::hypot(A(0, 0), A(0, 1)), ey = std::hypot(A(1, 0), A(1, 1));
  const int ox0 = clamped_floor(c.x() - ex - 1 - R, win_.x0, win_.x1 + 1);
  const int ox1 = clamped_ceil(c.x() + ex + 1 + R, win_.x0 - 1, win_.x1);
  const int oy0 = clamped_floor(c.y() - ey - 1 - R, win_.y0, win_.y1 + 1);
  const int oy1 = clamped_ceil(c.y() + ey + 1 + R, win_.y0 - 1, win_.y1);
  const bool any = ox0 <= ox1 && oy0 <= oy1;
  const int gx0 = ox0 - R, gy0 = oy0 - R;
  const int gw = any ? ox1 - ox0 + 1 + 2 * R : 0;
  const int gh = any ? oy1 - oy0 + 1 + 2 * R : 0;
  band_cells_.clear();
  for (auto& d : dC_) d.clear();
  band_row_.assign(1, 0);
  fit_runs_.clear();
  oact_.reset(0);

  if (any) {
    resize(static_cast<std::size_t>(gw) * static_cast<std::size_t>(gh));

    // ---- Exact coverage and its derivatives. A mapped pixel's bounding circle (radius rho
    // in the unit frame) is fully outside if |q| >= 1 + rho, inside if |q| <= 1 - rho; along
    // a row |q|² is a quadratic in x, so each row splits into outside / band / inside runs.
    const Eigen::Vector2d m1 = M.col(0);
    const double rho =
        0.5 * std::sqrt(std::max((M.col(0) + M.col(1)).squaredNorm(), (M.col(0) - M.col(1)).squaredNorm()));
    const double out2 = (1.0 + rho) * (1.0 + rho);
    const double in2 = rho < 1.0 ? (1.0 - rho) * (1.0 - rho) : -1.0;
    const double a2 = m1.squaredNorm();
    Eigen::Vector2d dc;
    Eigen::Matrix2d dA;
    band_.reset(gh);
    for (int ly = 0; ly < gh; ++ly) {
      const std::size_t row = static_cast<std::size_t>(ly) * gw;
      double* Crow = C_.data() + row;
      std::fill_n(Crow, gw, 0.0);
      const Eigen::Vector2d q0 = M * (Eigen::Vector2d(gx0, gy0 + ly) - c);
      const double b1 = q0.dot(m1), c0 = q0.squaredNorm();
      // |q0 + t m1|² < r2  <=>  t in (t_lo, t_hi); cells [first, last] (with a 1e-9 margin).
      const auto range = [&](double r2, double grow, int* first, int* last) {
        const double disc = b1 * b1 - a2 * (c0 - r2);
        if (!(disc > 0.0)) return false;
        const double s = std::sqrt(disc);
        *first = clamped_ceil((-b1 - s) / a2 - grow, 0, gw);
        *last = clamped_floor((-b1 + s) / a2 + grow, -1, gw - 1);
        return *first <= *last;
      };
      int o_first, o_last;
      if (range(out2, 1e-9, &o_first, &o_last)) {
        int i_first = o_last + 1, i_last = o_last;  // empty inner run unless found
        if (in2 > 0.0 && range(in2, -1e-9, &i_first, &i_last)) {
          i_first = std::max(i_first, o_first);
          i_last = std::min(i_last, o_last);
        }
        if (i_first > i_last) {
          i_first = o_last + 1;
          i_last = o_last;
        }
        std::fill(Crow + i_first, Crow + i_last + 1, 1.0);
        const auto band_run = [&](int a, int b) {  // [a, b)
          if (a >= b) return;
          band_.runs.push_back({a, b});
          Eigen::Vector2d q = q0 + static_cast<double>(a) * m1;
          for (int lx = a; lx < b; ++lx, q += m1) {
            Crow[lx] = coverage::detail::ellipse_coverage_unit_frame(q, M, A, &dc, &dA);
            band_cells_.push_back(row + lx);
            dC_[0].push_back(static_cast<float>(dc.x()));
            dC_[1].push_back(static_cast<float>(dc.y()));
            dC_[2].push_back(static_cast<float>(dA(0, 0)));
            dC_[3].push_back(static_cast<float>(dA(0, 1) + dA(1, 0)));
            dC_[4].push_back(static_cast<float>(dA(1, 1)));
          }
        };
        band_run(o_first, i_first);
        band_run(std::max(i_first, i_last + 1), o_last + 1);
      }
      band_.end_row();
      band_row_.push_back(static_cast<int>(band_cells_.size()));
    }

    // ---- Row pass on the output columns [R, gw - R), every grid row: on the band dilated
    // by R along the row; elsewhere C is constant over the kernel, T = (C, 0, ...). The
    // Jacobian channels are scattered from the band cells.
    tact_.reset(gh);
    for (int ly = 0; ly < gh; ++ly) {
      const std::size_t row = static_cast<std::size_t>(ly) * gw;
      std::copy_n(C_.data() + row + R, gw - 2 * R, T0_.data() + row + R);
      for (int kk = band_.off[ly]; kk < band_.off[ly + 1]; ++kk) {
        tact_.add(band_.runs[kk].a - R, band_.runs[kk].b + R, R, gw - R);
      }
      tact_.end_row();
      for (int kk = tact_.off[ly]; kk < tact_.off[ly + 1]; ++kk) {
        const std::size_t ia = row + tact_.runs[kk].a;
        const int len = tact_.runs[kk].b - tact_.runs[kk].a;
        double* t0 = T0_.data() + ia;
        double* t1 = T1_.data() + ia;
        std::fill_n(t0, len, 0.0);
        for (int m = -R; m <= R; ++m) {
          const double wm = K.w[m + R], dwm = K.dw[m + R];
          const double* src = C_.data() + ia - m;
          for (int j = 0; j < len; ++j) {
            t0[j] += wm * src[j];
            t1[j] += dwm * src[j];
          }
        }
      }
      if (full) {
        for (int b = band_row_[ly]; b < band_row_[ly + 1]; ++b) {
          const int lx = static_cast<int>(band_cells_[b] - row);
          const int m0 = std::max(-RH, R - lx), m1e = std::min(RH, gw - R - 1 - lx);
          for (int ch = 0; ch < 5; ++ch) {
            const float d = dC_[ch][b];
            float* t = TJ_[ch].data() + band_cells_[b];
            for (int m = m0; m <= m1e; ++m) t[m] += static_cast<float>(K.w[m + R]) * d;
          }
        }
      }
    }

    // ---- Output runs of rows [R, gh - R): the row-pass cells dilated by R along the column.
    // Elsewhere B = C (0 or 1). The column pass itself runs in the fit loop, on fit cells.
    window_union(tact_, R, R, gh - R, gw, &count_, &oact_);
  }

  // ---- Cost, exact gradient for (t, light), and for a full evaluation J^T J, over the fit
  // pixels, by segments: on the output runs the model is B (column pass here); between them
  // C is 0 or 1 (no band cell within R), so the model is the light alone. Residuals on the
  // output runs, times the local contrast, go to Rg_ for the adjoint.
  //
  // The light is affine over the disc: with (u, v) = (p - disc centre) / disc radius,
  //   I(p) = h(p) + k(p) B(p),  h = h0 + hx u + hy v,  k = k0 + kx u + ky v,
  // which covers both additive (background) and multiplicative (illumination) gradients,
  // vignetting to first order over one dot. Its six parameters enter linearly.
  const double hx = x[kHx], hy = x[kHy], kx = x[kKx], ky = x[kKy];
  const double inv_s = win_.radius > 0.0 ? 1.0 / win_.radius : 1.0;
  double cost = 0.0;
  double g_t = 0.0;
  std::array<double, kNumLight> g_light{};  // h, k, hx, hy, kx, ky
  // Moments 1, u, v, uu, uv, vv of the constant pixels outside and inside the ellipse (H).
  std::array<double, 6> mom_out{}, mom_in{};
  std::size_t n_model = 0;
  if (full) {
    std::size_t bound = 0;
    for (const Run& r : oact_.runs) bound += static_cast<std::size_t>(r.b - r.a);
    for (auto& v : J_) {
      if (v.size() < bound) v.resize(bound);
    }
  }
  if (o0_.size() < static_cast<std::size_t>(gw)) {
    o0_.resize(static_cast<std::size_t>(gw));
    o1_.resize(static_cast<std::size_t>(gw));
  }
  const auto constant = [&](const float* obs, int px0, int n, double v, bool inside) {
    const double hr = h + hy * v, kr = k + ky * v;
    const double base0 = inside ? hr + kr : hr, slope = inside ? hx + kx : hx;
    double c2 = 0.0, c1 = 0.0, cu = 0.0, su = 0.0, suu = 0.0;
    for (int j = 0; j < n; ++j) {
      const double u = (px0 + j - win_.cx) * inv_s;
      const double res = base0 + slope * u - obs[j];
      c2 += res * res;
      c1 += res;
      cu += res * u;
      su += u;
      suu += u * u;
    }
    cost += c2;
    g_light[0] += c1;
    g_light[2] += cu;
    g_light[3] += c1 * v;
    if (inside) {
      g_light[1] += c1;
      g_light[4] += cu;
      g_light[5] += c1 * v;
    }
    std::array<double, 6>& m = inside ? mom_in : mom_out;
    m[0] += n;
    m[1] += su;
    m[2] += n * v;
    m[3] += suu;
    m[4] += su * v;
    m[5] += n * v * v;
  };
  for (const Span& s : spans) {
    const float* row = image_->pixels.data() + static_cast<std::size_t>(s.y) * image_->width;
    const double v = (s.y - win_.cy) * inv_s;
    const double hr = h + hy * v, kr = k + ky * v;
    const bool row_in = any && s.y >= oy0 && s.y <= oy1;
    int px = s.x_begin;
    if (row_in) {
      const int oy = s.y - oy0;
      const std::size_t grow = static_cast<std::size_t>(s.y - gy0) * gw;
      const int xa = std::max(s.x_begin, ox0), xb = std::min(s.x_end, ox1 + 1);
      if (xa < xb) {
        constant(row + px, px, xa - px, v, false);  // left of the output region: B = 0
        px = xa;
        for (int kk = oact_.off[oy]; kk < oact_.off[oy + 1] && px < xb; ++kk) {
          const int ra = std::max(oact_.runs[kk].a + gx0, px), rb = std::min(oact_.runs[kk].b + gx0, xb);
          if (ra >= rb) continue;
          if (ra > px) constant(row + px, px, ra - px, v, C_[grow + (px - gx0)] > 0.5);
          const std::size_t i0 = grow + (ra - gx0);
          const int n = rb - ra;
          // Column pass: B and dB/dt of the run.
          double* B = o0_.data();
          double* dBt = o1_.data();
          std::fill_n(B, n, 0.0);
          std::fill_n(dBt, n, 0.0);
          for (int nn = -R; nn <= R; ++nn) {
            const double wn = K.w[nn + R], dwn = K.dw[nn + R];
            const std::size_t is = i0 - static_cast<std::ptrdiff_t>(nn) * gw;
            const double* s0 = T0_.data() + is;
            const double* s1 = T1_.data() + is;
            for (int j = 0; j < n; ++j) {
              B[j] += wn * s0[j];
              dBt[j] += wn * s1[j] + dwn * s0[j];
            }
          }
          double* rg = Rg_.data() + i0;
          const float* obs = row + ra;
          double c2 = 0.0, c1 = 0.0, cu = 0.0, ck = 0.0, cku = 0.0, ct = 0.0;
          for (int j = 0; j < n; ++j) {
            const double u = (ra + j - win_.cx) * inv_s;
            const double kp = kr + kx * u;
            const double res = hr + hx * u + kp * B[j] - obs[j];
            c2 += res * res;
            c1 += res;
            cu += res * u;
            ck += B[j] * res;
            cku += B[j] * res * u;
            ct += kp * dBt[j] * res;
            rg[j] = kp * res;
          }
          cost += c2;
          g_light[0] += c1;
          g_light[1] += ck;
          g_light[2] += cu;
          g_light[3] += c1 * v;
          g_light[4] += cku;
          g_light[5] += ck * v;
          g_t += ct;
          fit_runs_.push_back({static_cast<int>(i0), static_cast<int>(i0) + n});
          if (full) {
            float* jt = J_[kT].data() + n_model;
            float* jh = J_[kH].data() + n_model;
            float* jk = J_[kK].data() + n_model;
            float* jhx = J_[kHx].data() + n_model;
            float* jhy = J_[kHy].data() + n_model;
            float* jkx = J_[kKx].data() + n_model;
            float* jky = J_[kKy].data() + n_model;
            for (int j = 0; j < n; ++j) {
              const double u = (ra + j - win_.cx) * inv_s;
              const double kp = kr + kx * u;
              jt[j] = static_cast<float>(kp * dBt[j]);
              jh[j] = 1.0f;
              jk[j] = static_cast<float>(B[j]);
              jhx[j] = static_cast<float>(u);
              jhy[j] = static_cast<float>(v);
              jkx[j] = static_cast<float>(B[j] * u);
              jky[j] = static_cast<float>(B[j] * v);
            }
            for (int ch = 0; ch < 5; ++ch) {
              float* jj = J_[ch].data() + n_model;
              std::fill_n(jj, n, 0.0f);
              for (int nn = -RH; nn <= RH; ++nn) {
                const float wn = static_cast<float>(K.w[nn + R]);
                const float* src = TJ_[ch].data() + i0 - static_cast<std::ptrdiff_t>(nn) * gw;
                for (int j = 0; j < n; ++j) jj[j] += wn * src[j];
              }
              // Times the local contrast k(p) = jt's factor: k(p) = kr + kx u.
              for (int j = 0; j < n; ++j) jj[j] *= static_cast<float>(kr + kx * ((ra + j - win_.cx) * inv_s));
            }
          }
          n_model += static_cast<std::size_t>(n);
          px = rb;
        }
        if (px < xb) constant(row + px, px, xb - px, v, C_[grow + (px - gx0)] > 0.5);
        px = xb;
      }
    }
    if (px < s.x_end) constant(row + px, px, s.x_end - px, v, false);  // outside the output region
  }

  // ---- Adjoint for the geometry gradient: U = residuals convolved along the row, on the
  // band dilated by R along the column, then (K ⊛ r)(q) = Σ_n w_n U(q + n rows) at the band
  // cells q whose footprint lies in the grid (the others are > R from every fit pixel).
  Eigen::Matrix<double, 5, 1> g_geo = Eigen::Matrix<double, 5, 1>::Zero();
  if (any && !band_cells_.empty() && n_model > 0) {
    RowRuns& inner = inner_;
    inner.reset(gh);
    for (int ly = 0; ly < gh; ++ly) {
      if (ly >= R && ly < gh - R) {
        for (int kk = band_.off[ly]; kk < band_.off[ly + 1]; ++kk) inner.add(band_.runs[kk].a, band_.runs[kk].b, R, gw - R);
      }
      inner.end_row();
    }
    window_union(inner, R, 0, gh, gw, &count_, &uact_);
    for (int ly = 0; ly < gh; ++ly) {
      const std::size_t row = static_cast<std::size_t>(ly) * gw;
      for (int kk = uact_.off[ly]; kk < uact_.off[ly + 1]; ++kk) {
        const std::size_t ia = row + uact_.runs[kk].a;
        const int len = uact_.runs[kk].b - uact_.runs[kk].a;
        double* u = U_.data() + ia;
        std::fill_n(u, len, 0.0);
        for (int m = -R; m <= R; ++m) {
          const double wm = K.w[m + R];
          const double* src = Rg_.data() + ia + m;
          for (int j = 0; j < len; ++j) u[j] += wm * src[j];
        }
      }
    }
    for (int ly = R; ly < gh - R; ++ly) {
      for (int b = band_row_[ly]; b < band_row_[ly + 1]; ++b) {
        const std::size_t i = band_cells_[b];
        const int lx = static_cast<int>(i - static_cast<std::size_t>(ly) * gw);
        if (lx < R || lx >= gw - R) continue;
        double r = 0.0;
        for (int nn = -R; nn <= R; ++nn) r += K.w[nn + R] * U_[i + static_cast<std::ptrdiff_t>(nn) * gw];
        for (int ch = 0; ch < 5; ++ch) g_geo[ch] += dC_[ch][b] * r;
      }
    }
  }
  // Restore the zero invariants.
  for (const Run& r : fit_runs_) std::fill(Rg_.begin() + r.a, Rg_.begin() + r.b, 0.0);
  if (any) {
    for (int ly = 0; ly < gh; ++ly) {
      const std::size_t row = static_cast<std::size_t>(ly) * gw;
      for (int kk = tact_.off[ly]; kk < tact_.off[ly + 1]; ++kk) {
        const std::size_t ia = row + tact_.runs[kk].a;
        const int len = tact_.runs[kk].b - tact_.runs[kk].a;
        std::fill_n(T1_.data() + ia, len, 0.0);
        if (full) {
          for (auto& t : TJ_) std::fill_n(t.data() + ia, len, 0.0f);
        }
      }
    }
  }

  Params g;
  g << g_geo, g_t, g_light[0], g_light[1], g_light[2], g_light[3], g_light[4], g_light[5];
  ev->cost = cost;
  ev->boundary_pixels = static_cast<int>(n_model);
  ev->g = g;
  ev->has_normal = full;
  if (full) {
    // J^T J of the output cells: dot products of float rows, in float blocks of 256 summed
    // in double (H is only needed to ~1e-5).
    ParamMatrix H;
    const std::size_t n = n_model;
    for (int a = 0; a < kNumParams; ++a) {
      for (int b = a; b < kNumParams; ++b) {
        const float* ja = J_[a].data();
        const float* jb = J_[b].data();
        double sum = 0.0;
        for (std::size_t i0 = 0; i0 < n; i0 += 256) {
          const std::size_t i1 = std::min(n, i0 + 256);
          float block = 0.0f;
          for (std::size_t i = i0; i < i1; ++i) block += ja[i] * jb[i];
          sum += block;
        }
        H(a, b) = H(b, a) = sum;
      }
    }
    // The constant pixels: light gradients (1, u, v) for h, and for k inside the ellipse.
    const auto moments = [](const std::array<double, 6>& m) {
      Eigen::Matrix3d out;
      out << m[0], m[1], m[2], m[1], m[3], m[4], m[2], m[4], m[5];
      return out;
    };
    const Eigen::Matrix3d Mo = moments(mom_out), Mi = moments(mom_in);
    const int hi[3] = {kH, kHx, kHy}, ki[3] = {kK, kKx, kKy};
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        H(hi[a], hi[b]) += Mo(a, b) + Mi(a, b);
        H(hi[a], ki[b]) += Mi(a, b);
        H(ki[a], hi[b]) += Mi(a, b);
        H(ki[a], ki[b]) += Mi(a, b);
      }
    }
    ev->H = H;
  }
}

// ---------------------------------------------------------------------------------------
// Levenberg-Marquardt from *x. Converged when a step changes no geometry or blur parameter
// by more than 10% of its standard error (estimated from the residual) or 1e-8. When the
// iterations run out on a fit that creeps (a mis-specified model: large residuals), it
// counts as converged if its last steps were below kSettledPx.
//
// H (J^T J) is recomputed ("full" evaluation) at the start, after a step larger than
// kRefreshPx * max(1, 2σ), and after 4 steps without; otherwise the last one is re-used
// (rescaled for the blur, see rescaled_for_blur) with the exact gradient of each evaluation:
// a relative error e in H only slows convergence to a rate ~e per step, and J varies on the
// scale of the edge width (~1 px or 2σ), so such a step changes H by ~1%. The final step,
// below tolerance, is taken without evaluating it.
constexpr double kSettledPx = 2e-4;
constexpr double kRefreshPx = 0.01;

// The t column of J is k dB/dσ · dσ/dt, with dσ/dt = σ³/t changing much faster than
// dB/dσ once the blur is resolved (σ >~ 0.6 px): H computed at t_at, rescaled to t.
ParamMatrix rescaled_for_blur(const ParamMatrix& H, double t_at, double t) {
  constexpr double kResolved = 0.25;  // t at σ = 0.6
  if (!(t_at > kResolved) || !(t > kResolved)) return H;
  const double s_at = sigma_of_t(t_at), s = sigma_of_t(t);
  const double f = (s * s * s / t) / (s_at * s_at * s_at / t_at);
  ParamMatrix out = H;
  out.row(kT) *= f;
  out.col(kT) *= f;
  return out;
}
template <typename OutOfBounds>
bool levenberg_marquardt(Model* model, const std::vector<Span>& spans, const OutOfBounds& out_of_bounds,
                         int max_iterations, bool affine_light, Params* x_io, Evaluation* ev_out) {
  Params x = *x_io;
  std::size_t n_pixels = 0;
  for (const Span& s : spans) n_pixels += static_cast<std::size_t>(s.x_end - s.x_begin);
  // Even light: the four slopes stay where they are (0), their rows and columns decoupled.
  const auto evaluate = [&](const Params& at, bool full, Evaluation* e) {
    model->evaluate(spans, at, full, e);
    if (affine_light) return;
    for (int i = kHx; i <= kKy; ++i) {
      e->g[i] = 0.0;
      if (!e->has_normal) continue;
      e->H.row(i).setZero();
      e->H.col(i).setZero();
      e->H(i, i) = 1.0;
    }
  };
  Evaluation ev;
  evaluate(x, true, &ev);
  ParamMatrix H_at = ev.H;  // H where it was last computed, at t_at
  double t_at = x[kT];
  ParamMatrix H = H_at;
  const auto tolerances = [&](double cost) {
    const double sigma2 = cost / std::max<double>(1.0, static_cast<double>(n_pixels) - kNumParams);
    const ParamMatrix cov = H.ldlt().solve(ParamMatrix::Identity());
    Eigen::Matrix<double, kNumShape, 1> tol;
    for (int i = 0; i < kNumShape; ++i) {
      const double se = std::sqrt(std::max(0.0, sigma2 * cov(i, i)));
      tol[i] = std::isfinite(se) ? std::max(1e-8, 1e-1 * se) : 1e-8;
    }
    return tol;
  };
  Eigen::Matrix<double, kNumShape, 1> tol = tolerances(ev.cost);
  double lambda = 1e-6;
  bool converged = false;
  double last_accepted_step = std::numeric_limits<double>::infinity();
  int since_full = 0;
  for (int it = 0; it < max_iterations && !converged; ++it) {
    ParamMatrix Hd = H;
    for (int i = 0; i < kNumParams; ++i) Hd(i, i) += lambda * std::max(H(i, i), 1e-12);
    const Params delta = Hd.ldlt().solve(-ev.g);
    if (!delta.allFinite()) {
      lambda *= 10.0;
      if (lambda > 1e12) break;
      continue;
    }
    const bool small = (delta.head<kNumShape>().cwiseAbs().array() < tol.array()).all();
    const double step = delta.head<5>().cwiseAbs().maxCoeff();
    const Params x_new = x + delta;
    if (small) {
      // Within tolerance of the minimum: take the step without evaluating it (it is below
      // 10% of the standard errors, and inside the bounds unless x is on one).
      if (!out_of_bounds(x_new)) x = x_new;
      converged = true;
      break;
    }
    bool accepted = false;
    if (!out_of_bounds(x_new)) {
      Evaluation ev_new;
      const double sigma = sigma_of_t(x[kT]);
      const bool full = step > kRefreshPx * std::max(1.0, 2.0 * sigma) || since_full >= 4;
      evaluate(x_new, full, &ev_new);
      if (std::isfinite(ev_new.cost) && ev_new.cost <= ev.cost) {
        x = x_new;
        ev = ev_new;
        accepted = true;
        last_accepted_step = step;
        lambda = std::max(lambda * 0.1, 1e-12);
        if (ev.has_normal) {
          H = H_at = ev.H;
          t_at = x[kT];
          since_full = 0;
        } else {
          H = rescaled_for_blur(H_at, t_at, x[kT]);
          ++since_full;
        }
        tol = tolerances(ev.cost);
      }
    }
    if (!accepted) {
      lambda *= 10.0;
      if (lambda > 1e12) break;
    }
  }
  if (!converged && lambda <= 1e-3 && last_accepted_step < kSettledPx) converged = true;
  *x_io = x;
  *ev_out = ev;
  return converged;
}

// ---------------------------------------------------------------------------------------
// Start: threshold, connected component, moments, edge width.

double median(std::vector<double>* v) {
  if (v->empty()) return 0.0;
  const std::size_t mid = v->size() / 2;
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(mid), v->end());
  double m = (*v)[mid];
  if (v->size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(mid)));
  }
  return m;
}

// The q-quantile (0..1) of *v (reorders it).
double quantile(std::vector<double>* v, double q) {
  if (v->empty()) return 0.0;
  const std::size_t i = std::min(v->size() - 1, static_cast<std::size_t>(q * static_cast<double>(v->size())));
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(i), v->end());
  return (*v)[i];
}

// Otsu's threshold of the square's pixels (256 bins between lo and hi).
double otsu_threshold(const GrayImage& image, const Window& s, double lo, double hi) {
  constexpr int kBins = 256;
  std::array<double, kBins> hist{};
  const double scale = kBins / (hi - lo);
  // A grid of at most ~4096 samples: the histogram's shape needs no more.
  const int stride = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(s.size()) / 4096.0)));
  for (int y = s.y0; y <= s.y1; y += stride) {
    for (int x = s.x0; x <= s.x1; x += stride) {
      const int b = std::clamp(static_cast<int>((image.at(x, y) - lo) * scale), 0, kBins - 1);
      hist[b] += 1.0;
    }
  }
  double total = 0.0, sum = 0.0;
  for (int b = 0; b < kBins; ++b) {
    total += hist[b];
    sum += b * hist[b];
  }
  double w0 = 0.0, s0 = 0.0, best = -1.0;
  int best_bin = kBins / 2;
  for (int b = 0; b + 1 < kBins; ++b) {
    w0 += hist[b];
    s0 += b * hist[b];
    const double w1 = total - w0;
    if (w0 <= 0.0 || w1 <= 0.0) continue;
    const double d = s0 / w0 - (sum - s0) / w1;
    const double between = w0 * w1 * d * d;
    if (between > best) {
      best = between;
      best_bin = b;
    }
  }
  return lo + (best_bin + 1) / scale;
}

// Labels of the square's pixels: 0 background class, 1 the 4-connected component of the
// dot class containing the seed, 2 other pixels of the dot class.
struct Labels {
  std::vector<std::uint8_t> label;
  int count = 0;            // pixels labelled 1
  bool touches_edge = false;
  int bx0 = 0, by0 = 0, bx1 = -1, by1 = -1;  // bounding box of label 1 (image coordinates)
  double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0, syy = 0.0;  // label 1's moments about the seed
  int seed_x = 0, seed_y = 0;
};

Labels label_component(const GrayImage& image, const Window& s, double threshold, bool dark, int seed_x, int seed_y) {
  Labels L;
  const int side = s.side();
  const int height = s.y1 - s.y0 + 1;
  L.label.assign(s.size(), 0);
  for (int y = s.y0; y <= s.y1; ++y) {
    const float* row = image.pixels.data() + static_cast<std::size_t>(y) * image.width + s.x0;
    std::uint8_t* lab = L.label.data() + static_cast<std::size_t>(y - s.y0) * side;
    if (dark) {
      for (int q = 0; q < side; ++q) lab[q] = row[q] < threshold ? 2 : 0;
    } else {
      for (int q = 0; q < side; ++q) lab[q] = row[q] > threshold ? 2 : 0;
    }
  }
  const int sx = seed_x - s.x0, sy = seed_y - s.y0;
  if (L.label[static_cast<std::size_t>(sy) * side + sx] != 2) return L;
  L.seed_x = seed_x;
  L.seed_y = seed_y;
  L.bx0 = L.bx1 = seed_x;
  L.by0 = L.by1 = seed_y;
  // Scanline fill: each popped point grows into its whole run of the row, then the runs of
  // the rows above and below that touch it are pushed.
  std::vector<std::pair<int, int>> stack{{sx, sy}};
  while (!stack.empty()) {
    const auto [px, py] = stack.back();
    stack.pop_back();
    std::uint8_t* lab = L.label.data() + static_cast<std::size_t>(py) * side;
    if (lab[px] != 2) continue;
    int a = px, b = px;
    while (a > 0 && lab[a - 1] == 2) --a;
    while (b + 1 < side && lab[b + 1] == 2) ++b;
    std::fill(lab + a, lab + b + 1, 1);
    // Moments of the run [a, b] about the seed.
    const double n = b - a + 1;
    const double dx0 = a - sx, dx1 = b - sx, dy = py - sy;
    const double sum_x = 0.5 * n * (dx0 + dx1);
    const double sum_xx = (dx1 * (dx1 + 1) * (2 * dx1 + 1) - (dx0 - 1) * dx0 * (2 * dx0 - 1)) / 6.0;
    L.count += b - a + 1;
    L.sx += sum_x;
    L.sy += n * dy;
    L.sxx += sum_xx;
    L.sxy += sum_x * dy;
    L.syy += n * dy * dy;
    L.bx0 = std::min(L.bx0, a + s.x0);
    L.bx1 = std::max(L.bx1, b + s.x0);
    L.by0 = std::min(L.by0, py + s.y0);
    L.by1 = std::max(L.by1, py + s.y0);
    if (a == 0 || b == side - 1 || py == 0 || py == height - 1) L.touches_edge = true;
    for (const int ny : {py - 1, py + 1}) {
      if (ny < 0 || ny >= height) continue;
      const std::uint8_t* nl = L.label.data() + static_cast<std::size_t>(ny) * side;
      for (int q = a; q <= b; ++q) {
        if (nl[q] == 2 && (q == a || nl[q - 1] != 2)) stack.push_back({q, ny});
      }
    }
  }
  return L;
}

// Chessboard dilation by r of a side x height flag image.
std::vector<std::uint8_t> dilate(const std::vector<std::uint8_t>& in, int side, int height, int r) {
  if (r <= 0) return in;
  std::vector<std::uint8_t> tmp(in.size(), 0), out(in.size(), 0);
  std::vector<int> prefix(static_cast<std::size_t>(std::max(side, height)) + 1);
  for (int y = 0; y < height; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * side;
    prefix[0] = 0;
    for (int x = 0; x < side; ++x) prefix[x + 1] = prefix[x] + (in[row + x] ? 1 : 0);
    for (int x = 0; x < side; ++x) {
      tmp[row + x] = prefix[std::min(side, x + r + 1)] - prefix[std::max(0, x - r)] > 0;
    }
  }
  for (int x = 0; x < side; ++x) {
    prefix[0] = 0;
    for (int y = 0; y < height; ++y) prefix[y + 1] = prefix[y] + tmp[static_cast<std::size_t>(y) * side + x];
    for (int y = 0; y < height; ++y) {
      out[static_cast<std::size_t>(y) * side + x] = prefix[std::min(height, y + r + 1)] - prefix[std::max(0, y - r)] > 0;
    }
  }
  return out;
}

// Square of half-size `half` around pixel (ix, iy).
Window square_around(long ix, long iy, int half) {
  Window w;
  w.x0 = static_cast<int>(ix) - half;
  w.x1 = static_cast<int>(ix) + half;
  w.y0 = static_cast<int>(iy) - half;
  w.y1 = static_cast<int>(iy) + half;
  return w;
}

// An ellipse by centre, semi-axes and angle; and its inverse matrix (the unit-disk frame).
struct EllipseGuess {
  Eigen::Vector2d c{0.0, 0.0};
  double a = 0.0, b = 0.0, angle = 0.0;
  Eigen::Matrix2d inverse() const {
    Params x = Params::Zero();
    set_axes(a, b, angle, &x);
    return matrix_of(x).inverse();
  }
};

// The uniform ellipse of given area moments: semi-axes 2 sqrt(eigenvalues of the covariance).
bool ellipse_of_moments(const Eigen::Vector2d& c, double cxx, double cxy, double cyy, EllipseGuess* e) {
  const SymEigen s = sym_eigen(cxx, cxy, cyy);
  if (!(s.small > 0.0) || !std::isfinite(s.large)) return false;
  e->c = c;
  e->a = 2.0 * std::sqrt(s.large);
  e->b = 2.0 * std::sqrt(s.small);
  e->angle = s.angle;
  return true;
}

// The binary moments of the labelled component (+ 1/12 per axis: each pixel's own extent).
bool component_ellipse(const Labels& L, EllipseGuess* e) {
  if (L.count < 3) return false;
  const double n = L.count;
  const double mx = L.sx / n, my = L.sy / n;
  return ellipse_of_moments(Eigen::Vector2d(L.seed_x + mx, L.seed_y + my), L.sxx / n - mx * mx + 1.0 / 12.0,
                            L.sxy / n - mx * my, L.syy / n - my * my + 1.0 / 12.0, e);
}

// The pixels of `sub` within unit-frame distance [lo, hi] of `ref`, not labelled 2 (other
// objects) in the search window's labels; f(x, y) for each.
template <typename F>
void for_near(const Window& sub, const Window& search, const Labels& labels, const EllipseGuess& ref, double lo,
              double hi, const F& f) {
  const Eigen::Matrix2d M = ref.inverse();
  const double lo2 = lo > 0.0 ? lo * lo : -1.0, hi2 = hi * hi;
  const int side = search.side();
  for (int y = sub.y0; y <= sub.y1; ++y) {
    const std::uint8_t* lab = labels.label.data() + static_cast<std::size_t>(y - search.y0) * side - search.x0;
    Eigen::Vector2d q = M * (Eigen::Vector2d(sub.x0, y) - ref.c);
    for (int x = sub.x0; x <= sub.x1; ++x, q += M.col(0)) {
      const double d2 = q.squaredNorm();
      if (d2 > hi2 || d2 < lo2 || lab[x] == 2) continue;
      f(x, y);
    }
  }
}

// Grey-weighted area moments of w = (I - h) / k over the pixels within `pad` px outside
// `ref`: the ellipse of the same moments, the covariance corrected by + 1/12 (each pixel's
// own extent) - blur_variance.
bool grey_ellipse(const GrayImage& image, const Window& sub, const Window& search, const Labels& labels, double h,
                  double k, const EllipseGuess& ref, double pad, double blur_variance, EllipseGuess* out) {
  double m0 = 0.0, mx = 0.0, my = 0.0, mxx = 0.0, mxy = 0.0, myy = 0.0;
  const double ox = ref.c.x(), oy = ref.c.y();
  const double inv_k = 1.0 / k;
  for_near(sub, search, labels, ref, 0.0, 1.0 + pad / ref.b, [&](int x, int y) {
    const double w = (image.at(x, y) - h) * inv_k;
    const double dx = x - ox, dy = y - oy;
    m0 += w;
    mx += w * dx;
    my += w * dy;
    mxx += w * dx * dx;
    mxy += w * dx * dy;
    myy += w * dy * dy;
  });
  if (!(m0 > 0.5)) return false;
  mx /= m0;
  my /= m0;
  const double corr = 1.0 / 12.0 - blur_variance;
  return ellipse_of_moments(Eigen::Vector2d(ox + mx, oy + my), mxx / m0 - mx * mx + corr, mxy / m0 - mx * my,
                            myy / m0 - my * my + corr, out);
}

// PSF sigma from the edge width: Σ w(1 - w), w = (I - h) / k unclipped (so that noise
// averages out), over the pixels within `band` px of the ellipse, is perimeter * σ_e / √π
// for an erf edge of width σ_e, and σ_e² = σ² + 1/12 (the pixel box's variance along any
// direction).
double edge_sigma(const GrayImage& image, const Window& sub, const Window& search, const Labels& labels, double h,
                  double k, const EllipseGuess& e, double band) {
  double sum = 0.0;
  const double inv_k = 1.0 / k;
  for_near(sub, search, labels, e, 1.0 - band / e.b, 1.0 + band / e.b, [&](int x, int y) {
    const double w = (image.at(x, y) - h) * inv_k;
    sum += w * (1.0 - w);
  });
  const double perimeter = kPi * (3.0 * (e.a + e.b) - std::sqrt((3.0 * e.a + e.b) * (e.a + 3.0 * e.b)));
  const double se = std::sqrt(kPi) * sum / perimeter;
  const double s2 = se * se - 1.0 / 12.0;
  return s2 > 0.0 && se > 0.0 ? std::sqrt(s2) : 0.0;
}

// Pixels of the square to leave out of the fit: clutter (neighbouring dots, a board edge)
// well outside the ellipse of x. Seeds: pixels more than 3 + 2σ px outside the ellipse that,
// averaged over 3x3 (robust to noise), are more than halfway from the background grey to the
// dot grey. The seeds are dilated by 2 + 2σ px (the neighbour's own blurred edge), not
// closer than 1 + σ px to the ellipse.
void build_mask(const GrayImage& image, const Window& w, const Params& x, std::vector<std::uint8_t>* mask) {
  const int side = w.side();
  const int height = w.y1 - w.y0 + 1;
  const std::size_t n = w.size();
  mask->assign(n, 0);
  const Eigen::Matrix2d M = matrix_of(x).inverse();
  const Eigen::Vector2d c(x[kCx], x[kCy]);
  const SymEigen e = sym_eigen(x[kS11], x[kS12], x[kS22]);
  const double sigma = sigma_of_t(x[kT]);
  const Light light(x, w);
  // |M v| >= |v| / a, so unit-frame distance d / b beyond the unit circle is >= d px outside.
  const double bb = std::max(e.small, 0.5);
  const double far_u = 1.0 + (3.0 + 2.0 * sigma) / bb;
  const double near_u = 1.0 + (1.0 + sigma) / bb;
  const auto unit_d2 = [&](int px, int y) { return (M * (Eigen::Vector2d(px, y) - c)).squaredNorm(); };
  const auto v = [&](int px, int y) { return (image.at(px, y) - light.background(px, y)) / light.contrast(px, y); };
  // Seeds: dot-like pixels of the far zone. Along a row |M (p - c)|² is a quadratic in x,
  // so the row's part inside far_u is skipped as a whole.
  std::vector<std::uint8_t> seed;
  const Eigen::Vector2d m1 = M.col(0);
  const double a2 = m1.squaredNorm();
  for (int r = 0; r < height; ++r) {
    const int y = w.y0 + r;
    const Eigen::Vector2d q0 = M * (Eigen::Vector2d(w.x0, y) - c);
    const double b1 = q0.dot(m1), disc = b1 * b1 - a2 * (q0.squaredNorm() - far_u * far_u);
    int skip_a = side, skip_b = side;  // [skip_a, skip_b): within far_u (conservatively)
    if (disc > 0.0) {
      const double sq = std::sqrt(disc);
      skip_a = clamped_ceil((-b1 - sq) / a2 + 1e-9, 0, side);
      skip_b = clamped_floor((-b1 + sq) / a2 - 1e-9, -1, side - 1) + 1;
    }
    for (int q = 0; q < side; ++q) {
      if (q == skip_a && skip_b > skip_a) {
        q = skip_b - 1;
        continue;
      }
      const int px = w.x0 + q;
      const std::size_t i = static_cast<std::size_t>(r) * side + q;
      if (!(v(px, y) > 0.5)) continue;
      if (!(unit_d2(px, y) > far_u * far_u)) continue;
      bool s = false;
      if (r > 0 && q > 0 && r + 1 < height && q + 1 < side) {
        double sum = 0.0;
        for (int dr = -1; dr <= 1; ++dr) {
          for (int dq = -1; dq <= 1; ++dq) sum += v(px + dq, y + dr);
        }
        s = sum > 4.5;
      }
      if (s) {
        if (seed.empty()) seed.assign(n, 0);
        seed[i] = 1;
      }
    }
  }
  if (seed.empty()) return;
  const std::vector<std::uint8_t> grown = dilate(seed, side, height, 2 + static_cast<int>(std::ceil(2.0 * sigma)));
  for (int r = 0; r < height; ++r) {
    for (int q = 0; q < side; ++q) {
      const std::size_t i = static_cast<std::size_t>(r) * side + q;
      if (grown[i] && unit_d2(w.x0 + q, w.y0 + r) > near_u * near_u) (*mask)[i] = 1;
    }
  }
}

using locate_detail::fail;

// ---------------------------------------------------------------------------------------
// "model_centroid": the fitted model's centre moved to the area centroid of the dot.
//
// For an ellipse the fitted centre is the region's centroid. A dot bent by lens distortion
// is not an ellipse, and a least-squares ellipse then centres elsewhere, by a second-order
// amount (up to ~0.03 px for a 60-px dot in the corner of a strong lens, docs/bias_model.md).
// The centroid of the region S follows from the fit's residual r = I - M: blurring keeps
// first moments, and M is symmetric about the fitted centre c, so
//   c_S - c = sum_p (p - c) r(p) / (k * area),
// summed over the band where S and the fitted ellipse differ (the boundary +- 0.5 px +
// 2.5 sigma + 1% of the semi-major axis; its noise is that of a centroid over the band
// only, ~1.4x the fit's own, docs/locator_benchmark.md). The
// calibration's bias model predicts exactly this centroid (circlecal/circle_image.hpp).
// Returns false (no correction) when the band leaves the image, holds clutter, or a ring
// just beyond it is not background (a neighbour's edge close enough to reach the band).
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


class ModelFitLocator final : public Locator {
 public:
  ModelFitLocator(const LocatorOptions& options, bool centroid) : options_(options), centroid_(centroid) {}
  std::string_view name() const override { return centroid_ ? "model_centroid" : "model_fit"; }
  LocateResult locate(const GrayImage& image, const DotHint& hint) const override;

 private:
  LocatorOptions options_;
  bool centroid_;  // "model_centroid": report the area centroid (centroid_correction)
};

LocateResult ModelFitLocator::locate(const GrayImage& image, const DotHint& hint) const {
  // ---- Guards.
  if (image.empty() ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
    return fail(LocateStatus::invalid_input, "empty image");
  }
  const double r0 = hint.radius_px;
  if (!std::isfinite(r0) || r0 < 1.5 || r0 > 2000.0) {
    return fail(LocateStatus::invalid_input, "hint radius outside [1.5, 2000] px");
  }
  if (!hint.center_px.allFinite() || std::abs(hint.center_px.x()) > 1e9 || std::abs(hint.center_px.y()) > 1e9) {
    return fail(LocateStatus::invalid_input, "non-finite hint centre");
  }
  const double scale = std::isfinite(options_.window_scale) ? options_.window_scale : 1.6;
  const double hcx = hint.center_px.x();
  const double hcy = hint.center_px.y();
  const long icx = std::lround(hcx);
  const long icy = std::lround(hcy);
  const int core_cr = static_cast<int>(std::ceil(std::max(1.0, 0.25 * r0))) + 1;
  if (icx - core_cr < 0 || icy - core_cr < 0 || icx + core_cr >= image.width || icy + core_cr >= image.height) {
    return fail(LocateStatus::touches_border, "the hinted dot is at the image border");
  }

  // ---- Search window around the hint (grown while the dot's component touches its edge).
  // First 1.3 hint radii + 4 px (a dot up to ~1.1x the hint, 0.1 radii off), grown 1.5x at
  // a time up to 6 radii.
  // The window is clipped to the image: a dot near the border is fine as long as its own
  // region does not reach the border.
  int half = static_cast<int>(std::ceil(1.3 * r0 + 4.0));
  const int max_half = static_cast<int>(std::ceil(6.0 * r0 + 10.0));
  Window search;
  Labels labels;
  double h0 = 0.0, k0 = 0.0, threshold = 0.0;
  bool dark = true;
  int seed_x = static_cast<int>(icx), seed_y = static_cast<int>(icy);
  for (;;) {
    search = square_around(icx, icy, half);
    search.x0 = std::max(search.x0, 0);
    search.y0 = std::max(search.y0, 0);
    search.x1 = std::min(search.x1, image.width - 1);
    search.y1 = std::min(search.y1, image.height - 1);
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    for (int y = search.y0; y <= search.y1; ++y) {
      const float* row = image.pixels.data() + static_cast<std::size_t>(y) * image.width;
      for (int x = search.x0; x <= search.x1; ++x) {
        if (!std::isfinite(row[x])) return fail(LocateStatus::invalid_input, "non-finite pixel in the window");
        lo = std::min(lo, row[x]);
        hi = std::max(hi, row[x]);
      }
    }
    if (!(hi - lo >= options_.min_contrast)) {
      return fail(LocateStatus::no_contrast, "dot and background greys differ by less than min_contrast");
    }
    const double otsu = otsu_threshold(image, search, lo, hi);
    // The dot's class: the hint's, or that of the grey around the hint centre.
    const double core_r = std::max(1.0, 0.25 * r0);
    double core_sum = 0.0;
    int core_n = 0;
    const int cr = static_cast<int>(std::ceil(core_r));
    for (int y = static_cast<int>(icy) - cr; y <= static_cast<int>(icy) + cr; ++y) {
      for (int x = static_cast<int>(icx) - cr; x <= static_cast<int>(icx) + cr; ++x) {
        if ((x - hcx) * (x - hcx) + (y - hcy) * (y - hcy) > core_r * core_r) continue;
        core_sum += image.at(x, y);
        ++core_n;
      }
    }
    if (core_n == 0) {
      core_sum = image.at(static_cast<int>(icx), static_cast<int>(icy));
      core_n = 1;
    }
    const bool core_dark = core_sum / core_n < otsu;
    if (hint.polarity == Polarity::automatic) {
      dark = core_dark;
    } else {
      dark = hint.polarity == Polarity::dark;
      if (dark != core_dark) return fail(LocateStatus::no_contrast, "the dot's polarity is the opposite of the hint's");
    }
    // Seed: the dot-class pixel nearest the hint centre.
    const auto find_seed = [&](double thr) {
      double best = std::numeric_limits<double>::infinity();
      const int sr = cr + 1;
      for (int y = static_cast<int>(icy) - sr; y <= static_cast<int>(icy) + sr; ++y) {
        for (int x = static_cast<int>(icx) - sr; x <= static_cast<int>(icx) + sr; ++x) {
          const float v = image.at(x, y);
          if (!(dark ? v < thr : v > thr)) continue;
          const double d2 = (x - hcx) * (x - hcx) + (y - hcy) * (y - hcy);
          if (d2 < best) {
            best = d2;
            seed_x = x;
            seed_y = y;
          }
        }
      }
      return std::isfinite(best);
    };
    if (!find_seed(otsu)) return fail(LocateStatus::no_contrast, "no dot at the hint");
    labels = label_component(image, search, otsu, dark, seed_x, seed_y);
    const auto at_image_border = [&] {
      return labels.bx0 == 0 || labels.by0 == 0 || labels.bx1 == image.width - 1 || labels.by1 == image.height - 1;
    };
    if (at_image_border()) return fail(LocateStatus::touches_border, "the dot's region reaches the image border");
    bool grow = labels.touches_edge;
    if (!grow) {
      // Greys: background around the component, dot from its upper quartile of contrast.
      // Sampled on a grid of about 1000 points (medians need no more).
      const int ext = std::max(3, (std::max(labels.bx1 - labels.bx0, labels.by1 - labels.by0) + 1) / 2);
      std::vector<double> bg, fg;
      const int side = search.side();
      const int ya = std::max(search.y0, labels.by0 - ext), yb = std::min(search.y1, labels.by1 + ext);
      const int xa = std::max(search.x0, labels.bx0 - ext), xb = std::min(search.x1, labels.bx1 + ext);
      const int stride = std::max(1, static_cast<int>(std::sqrt((yb - ya + 1.0) * (xb - xa + 1.0) / 1000.0)));
      for (int y = ya; y <= yb; y += stride) {
        for (int x = xa; x <= xb; x += stride) {
          const std::uint8_t l = labels.label[static_cast<std::size_t>(y - search.y0) * side + (x - search.x0)];
          if (l == 0) bg.push_back(image.at(x, y));
          else if (l == 1) fg.push_back(image.at(x, y));
        }
      }
      if (bg.empty() || fg.empty()) return fail(LocateStatus::no_contrast, "no background around the dot");
      h0 = median(&bg);
      for (double& v : fg) v = dark ? h0 - v : v - h0;
      k0 = quantile(&fg, 0.75) * (dark ? -1.0 : 1.0);
      if (!(std::abs(k0) >= options_.min_contrast)) {
        return fail(LocateStatus::no_contrast, "dot and background greys differ by less than min_contrast");
      }
      // Re-label at mid-grey unless Otsu's threshold is already close to it (the component
      // only serves as the reference for the grey-weighted moments and to exclude others).
      threshold = h0 + 0.5 * k0;
      if (std::abs(otsu - threshold) > 0.2 * std::abs(k0)) {
        if (!find_seed(threshold)) return fail(LocateStatus::no_contrast, "no dot at the hint");
        labels = label_component(image, search, threshold, dark, seed_x, seed_y);
        if (at_image_border()) return fail(LocateStatus::touches_border, "the dot's region reaches the image border");
        grow = labels.touches_edge;
      }
    }
    if (!grow) break;
    if (half >= max_half) return fail(LocateStatus::did_not_converge, "no isolated dot at the hint");
    half = std::min(max_half, static_cast<int>(std::ceil(1.5 * half)));
  }

  // ---- Initial ellipse and blur: grey moments within 2 px (+ 2.5 σ) of the component's
  // binary-moment ellipse, edge width over ±4 px (+ 3.5 σ) around the resulting ellipse;
  // twice when the first pass finds blur (then with the blur's variance taken out).
  Eigen::Vector2d c0;
  double a0 = 0.0, b0 = 0.0, angle0 = 0.0, sigma0 = 0.0;
  EllipseGuess binary;
  if (!component_ellipse(labels, &binary)) return fail(LocateStatus::did_not_converge, "degenerate dot moments");
  EllipseGuess guess = binary;
  for (int pass = 0; pass < 2; ++pass) {
    // Pixels within the band of the component's bounding box, within the search window.
    const double band = 4.0 + 3.5 * sigma0;
    const int pad = static_cast<int>(std::ceil(band)) + 2;
    Window sub;
    sub.x0 = std::max(search.x0, labels.bx0 - pad);
    sub.x1 = std::min(search.x1, labels.bx1 + pad);
    sub.y0 = std::max(search.y0, labels.by0 - pad);
    sub.y1 = std::min(search.y1, labels.by1 + pad);
    const double blur_var = sigma0 > 0.0 ? make_kernel(t_of_sigma(sigma0)).variance() : 0.0;
    if (!grey_ellipse(image, sub, search, labels, h0, k0, binary, 2.0 + 2.5 * sigma0, blur_var, &guess)) {
      return fail(LocateStatus::did_not_converge, "degenerate dot moments");
    }
    const double s = edge_sigma(image, sub, search, labels, h0, k0, guess, band);
    const double previous = sigma0;
    sigma0 = s < 0.25 ? 0.0 : std::min(s, std::max(3.0, guess.b));
    if (sigma0 < 0.7 && previous == 0.0) break;  // sharp enough: no second pass
  }
  c0 = guess.c;
  a0 = guess.a;
  b0 = guess.b;
  angle0 = guess.angle;
  if (!(b0 > 0.5) || !(a0 < 1e4)) return fail(LocateStatus::did_not_converge, "degenerate dot moments");

  Params x;
  x << c0.x(), c0.y(), 0.0, 0.0, 0.0, t_of_sigma(sigma0), h0, k0, 0.0, 0.0, 0.0, 0.0;
  set_axes(a0, b0, angle0, &x);
  const double r_eff = std::sqrt(a0 * b0);
  const double sigma_max = std::clamp(std::max(3.0, b0), 3.0, 8.0);
  const double t_max = t_of_sigma(sigma_max);
  const auto out_of_bounds = [&](const Params& p) {
    if (!spd(p)) return true;
    if (std::hypot(p[kCx] - c0.x(), p[kCy] - c0.y()) > 0.5 * r_eff + 1.0) return true;
    if (p[kT] < kTMin || p[kT] > t_max) return true;
    const SymEigen e = sym_eigen(p[kS11], p[kS12], p[kS22]);
    return e.small <= 0.5 || e.large > 3.0 * a0;
  };

  // ---- Fit window: a disc around the centre, holding the dot, its blur and a background
  // ring; a second attempt from the first fit if that came out larger than its disc.
  thread_local Model model;
  Evaluation ev;
  bool converged = false;
  Window win;  // the last fit's window: the reference of the light's slopes
  std::vector<Span> spans;  // and its pixels
  for (int attempt = 0; attempt < 2; ++attempt) {
    const SymEigen e = sym_eigen(x[kS11], x[kS12], x[kS22]);
    const double sigma = sigma_of_t(x[kT]);
    const long fcx = std::lround(x[kCx]), fcy = std::lround(x[kCy]);
    const double want = std::max(scale * std::sqrt(e.large * e.small) + 2.0 + 2.0 * sigma, e.large + 3.0 + 3.0 * sigma);
    // The dot's bounding box plus its blur and half a pixel must be inside the image; the fit
    // disc itself is clipped to the image (a dot near the border keeps a one-sided rim).
    const Eigen::Matrix2d A = matrix_of(x);
    const double half_x = A.row(0).norm(), half_y = A.row(1).norm();  // extents of A * unit disk
    const double rim = 0.5 + sigma;
    if (x[kCx] - half_x - rim < -0.5 || x[kCy] - half_y - rim < -0.5 || x[kCx] + half_x + rim > image.width - 0.5 ||
        x[kCy] + half_y + rim > image.height - 0.5) {
      return fail(LocateStatus::touches_border, "the dot's neighbourhood leaves the image");
    }
    const Window previous = win;
    win = square_around(fcx, fcy, static_cast<int>(std::ceil(want)));
    win.x0 = std::max(win.x0, 0);
    win.y0 = std::max(win.y0, 0);
    win.x1 = std::min(win.x1, image.width - 1);
    win.y1 = std::min(win.y1, image.height - 1);
    win.cx = x[kCx];
    win.cy = x[kCy];
    win.radius = want;
    if (attempt > 0) {  // the same light, referred to the new disc
      const Light light(x, previous);
      const double f = win.radius * light.inv_s;
      x[kH] = light.background(win.cx, win.cy);
      x[kK] = light.contrast(win.cx, win.cy);
      x[kHx] *= f;
      x[kHy] *= f;
      x[kKx] *= f;
      x[kKy] *= f;
    }

    // Levenberg-Marquardt on the disc minus clutter. The mask depends on the geometry; the
    // fit is repeated while the mask from its result changes (in practice at most once).
    std::vector<std::uint8_t> mask, new_mask;
    build_mask(image, win, x, &mask);
    spans = disc_spans(win, &mask);
    model.bind(&image, win);
    for (int round = 0; round < 3; ++round) {
      converged = levenberg_marquardt(&model, spans, out_of_bounds, std::max(1, options_.max_iterations),
                                      options_.affine_light, &x, &ev);
      if (!converged || out_of_bounds(x)) break;
      build_mask(image, win, x, &new_mask);
      if (new_mask == mask) break;
      mask.swap(new_mask);
      spans = disc_spans(win, &mask);
    }
    if (!converged || out_of_bounds(x)) break;
    const SymEigen fitted = sym_eigen(x[kS11], x[kS12], x[kS22]);
    const double reach =
        std::hypot(x[kCx] - win.cx, x[kCy] - win.cy) + fitted.large + 2.0 + 2.0 * sigma_of_t(x[kT]);
    if (reach <= win.radius) break;
    if (attempt == 1) return fail(LocateStatus::touches_border, "the dot's neighbourhood leaves the image");
  }

  if (!converged || out_of_bounds(x) || !x.allFinite()) {
    return fail(LocateStatus::did_not_converge, converged ? "the fit ran away from the start" : "the fit did not converge");
  }
  const double k = Light(x, win).contrast(x[kCx], x[kCy]);
  if (!(std::abs(k) >= options_.min_contrast)) {
    return fail(LocateStatus::no_contrast, "fitted contrast below min_contrast");
  }
  if ((hint.polarity == Polarity::dark && k > 0.0) || (hint.polarity == Polarity::light && k < 0.0)) {
    return fail(LocateStatus::no_contrast, "the fitted dot's polarity is the opposite of the hint's");
  }

  // ---- Result.
  const SymEigen e = sym_eigen(x[kS11], x[kS12], x[kS22]);
  const double a = e.large;
  const double b = e.small;
  const double angle = e.angle;
  const double sigma = sigma_of_t(x[kT]);
  LocateResult r;
  r.status = LocateStatus::ok;
  r.center_px = Eigen::Vector2d(x[kCx], x[kCy]);
  if (centroid_) {
    Eigen::Vector2d delta;
    if (centroid_correction(image, x, win, spans, &delta) && delta.norm() < 0.5) r.center_px += delta;
  }
  r.radius_px = std::sqrt(a * b);
  r.ellipse.center_px = r.center_px;
  r.ellipse.semi_axis_a_px = a;
  r.ellipse.semi_axis_b_px = b;
  r.ellipse.angle_rad = angle;
  r.polarity = k < 0.0 ? Polarity::dark : Polarity::light;
  r.contrast = std::abs(k);
  r.edge_points = ev.boundary_pixels;
  r.psf_sigma_px = sigma;
  if (!r.center_px.allFinite() || !std::isfinite(r.radius_px) || !std::isfinite(angle)) {
    return fail(LocateStatus::did_not_converge, "non-finite fit");
  }
  return r;
}

}  // namespace

std::unique_ptr<Locator> make_model_fit_locator(const LocatorOptions& options) {
  return std::make_unique<ModelFitLocator>(options, false);
}

std::unique_ptr<Locator> make_model_centroid_locator(const LocatorOptions& options) {
  return std::make_unique<ModelFitLocator>(options, true);
}

}  // namespace circlecal

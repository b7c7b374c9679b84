#pragma once
// model_fit's parameters, geometry helpers, blur kernel, fit pixels, light and the model
// (Model::evaluate in model_fit_model.cpp). The method: model_fit.cpp. Private to the library.

#include <circlecal/image.hpp>

#include "util/byte_scan.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace circlecal::model_fit_detail {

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

inline Eigen::Matrix2d matrix_of(const Params& x) {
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

inline SymEigen sym_eigen(double p, double q, double s) {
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

inline bool spd(const Params& x) {
  return x.allFinite() && x[kS11] > 0.0 && x[kS22] > 0.0 && x[kS11] * x[kS22] - x[kS12] * x[kS12] > 0.0;
}

// Symmetric A with semi-axes a, b, the first at `angle`.
inline void set_axes(double a, double b, double angle, Params* x) {
  const double cs = std::cos(angle), sn = std::sin(angle);
  (*x)[kS11] = a * cs * cs + b * sn * sn;
  (*x)[kS12] = (a - b) * cs * sn;
  (*x)[kS22] = a * sn * sn + b * cs * cs;
}

// floor / ceil of v clamped to [lo, hi] (v may be huge or NaN while a fit runs away).
inline int clamped_floor(double v, int lo, int hi) {
  if (!(v > lo)) return lo;
  if (!(v < hi)) return hi;
  return static_cast<int>(std::floor(v));
}
inline int clamped_ceil(double v, int lo, int hi) {
  if (!(v > lo)) return lo;
  if (!(v < hi)) return hi;
  return static_cast<int>(std::ceil(v));
}

// A row's chord of the ellipse scaled by `radius` in its unit frame: the roots qa <= qb of
// |q0 + q m|² = radius² (q0 the row's first pixel and m = M e_x, both in the unit frame; q
// counts pixels along the row). False when the row misses it (or m = 0).
inline bool chord_roots(const Eigen::Vector2d& q0, const Eigen::Vector2d& m, double radius, double* qa, double* qb) {
  const double a = m.squaredNorm(), b = q0.dot(m);
  const double disc = b * b - a * (q0.squaredNorm() - radius * radius);
  if (!(disc > 0.0) || !(a > 0.0)) return false;
  const double s = std::sqrt(disc);
  *qa = (-b - s) / a;
  *qb = (-b + s) / a;
  return true;
}

// ---------------------------------------------------------------------------------------
// The blur kernel: w_m = t^(m²) / Z for |m| <= R, and dw_m / dt.

constexpr double kTMin = -0.15;    // lower bound of t (mild sharpening)
constexpr double kTailLog = 11.5;  // taps below exp(-kTailLog) of the centre tap are dropped
constexpr int kMaxRadius = 48;

inline double t_of_sigma(double sigma) { return sigma > 0.05 ? std::exp(-0.5 / (sigma * sigma)) : 0.0; }
inline double sigma_of_t(double t) { return t > 0.0 && t < 1.0 ? std::sqrt(-0.5 / std::log(t)) : 0.0; }

// Even in m (w and dw depend on m² only, bit for bit): the passes fold the taps ±m.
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

inline Kernel make_kernel(double t) {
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
  bool operator==(const Span& o) const { return y == o.y && x_begin == o.x_begin && x_end == o.x_end; }
};

// The square window and the disc of fit pixels inscribed in it.
struct Window {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // inclusive square
  double cx = 0.0, cy = 0.0;             // disc centre
  double radius = 0.0;                   // disc radius
  int side() const { return x1 - x0 + 1; }
  double inv_radius() const { return radius > 0.0 ? 1.0 / radius : 1.0; }  // 1 / the disc's radius (the light's scale)
  std::size_t size() const { return static_cast<std::size_t>(side()) * static_cast<std::size_t>(y1 - y0 + 1); }
};

// The disc's pixels [*xa, *xb] of row y (within the square); false when the row misses
// the disc.
inline bool disc_chord(const Window& w, int y, int* xa, int* xb) {
  const double dy = y - w.cy;
  const double rem = w.radius * w.radius - dy * dy;
  if (rem < 0.0) return false;
  const double wx = std::sqrt(rem);
  *xa = std::max(w.x0, static_cast<int>(std::ceil(w.cx - wx)));
  *xb = std::min(w.x1, static_cast<int>(std::floor(w.cx + wx)));
  return true;
}

// Runs of disc pixels, skipping those flagged in `excluded` (square-sized, row-major; empty:
// none).
inline std::vector<Span> disc_spans(const Window& w, const std::vector<std::uint8_t>& excluded) {
  std::vector<Span> spans;
  const int side = w.side();
  for (int y = w.y0; y <= w.y1; ++y) {
    int xa, xb;
    if (!disc_chord(w, y, &xa, &xb)) continue;
    if (excluded.empty()) {
      if (xb >= xa) spans.push_back({y, xa, xb + 1});
      continue;
    }
    // In the row's columns q = x - x0: runs of kept (0) flags in [qa, qb].
    const std::uint8_t* row = excluded.data() + static_cast<std::size_t>(y - w.y0) * side;
    const int qa = xa - w.x0, qb = xb - w.x0;
    for (int q = qa; q <= qb;) {
      const int begin = util::find_forward<true>(row, q, qb + 1, 0);  // the next kept pixel
      q = util::find_forward<false>(row, begin, qb + 1, 0);           // the next excluded one
      if (q > begin) spans.push_back({y, begin + w.x0, q + w.x0});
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
        inv_s(w.inv_radius()) {}
  double background(double px, double py) const { return h + (hx * (px - cx) + hy * (py - cy)) * inv_s; }
  double contrast(double px, double py) const { return k + (kx * (px - cx) + ky * (py - cy)) * inv_s; }
};

// Per window row, prefix sums over its columns of the grey I, I u and I² (u = (x - cx) /
// radius, the light's coordinate, see Light): the sums over any run of the row's disc
// pixels in O(1) (the sums start at the disc, shared by each four rows). Row r's sums are
// at [r * (side + 1), (r + 1) * (side + 1)).
struct RowSums {
  Window win;
  double inv_s = 1.0;  // win.inv_radius()
  std::vector<double> i, iu, ii;
  // The sums over the n pixels of row y from px0 (inside the window): Σ1, Σu and Σu² in
  // closed form, ΣI, ΣI u and ΣI² from the prefix sums.
  struct Run {
    double n = 0.0, su = 0.0, suu = 0.0, si = 0.0, siu = 0.0, sii = 0.0;
  };
  Run run(int y, int px0, int n) const {
    Run s;
    const int side = win.side();
    const std::size_t a = static_cast<std::size_t>(y - win.y0) * (side + 1) + (px0 - win.x0), b = a + n;
    s.si = i[b] - i[a];
    s.siu = iu[b] - iu[a];
    s.sii = ii[b] - ii[a];
    const double d = px0 - win.cx, nn = n, t1 = 0.5 * nn * (nn - 1.0), t2 = t1 * (2.0 * nn - 1.0) / 3.0;
    s.n = nn;
    s.su = (nn * d + t1) * inv_s;
    s.suu = (nn * d * d + 2.0 * d * t1 + t2) * inv_s * inv_s;
    return s;
  }
};

// The sums of `window`'s rows of `image` (re-using out's buffers).
void bind_row_sums(const GrayImage& image, const Window& window, RowSums* out);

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
  void reset(int rows) {
    runs.clear();
    off.assign(1, 0);
    off.reserve(static_cast<std::size_t>(rows) + 1);
  }
  void end_row() { off.push_back(static_cast<int>(runs.size())); }
  // Appends cell q (after the current row's cells) to the current row: its last run grows
  // when q is that run's end, else q starts a run.
  void add_cell(int q) {
    if (static_cast<int>(runs.size()) > off.back() && runs.back().b == q) {
      ++runs.back().b;
    } else {
      runs.push_back({q, q + 1});
    }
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
// [y - R, y + R] of in's runs, clipped to [0, width), as maximal runs. Each input row is a
// bitmap of 64-bit words; an output row is the OR of its 2R + 1 rows' words, its runs read
// off by counting trailing zeros (a few word operations per row and run, whatever the
// number of runs merged).
inline void window_union(const RowRuns& in, int R, int y_begin, int y_end, int width,
                         std::vector<std::uint64_t>* scratch, RowRuns* out) {
  const int rows = static_cast<int>(in.off.size()) - 1;
  const std::size_t words = static_cast<std::size_t>(std::max(0, width) + 63) / 64;
  out->reset(y_end - y_begin);
  // Rows' bitmaps, then one row of the OR.
  scratch->assign((static_cast<std::size_t>(std::max(0, rows)) + 1) * words, 0);
  std::uint64_t* acc = scratch->data() + static_cast<std::size_t>(std::max(0, rows)) * words;
  for (int y = 0; y < rows; ++y) {
    std::uint64_t* bits = scratch->data() + static_cast<std::size_t>(y) * words;
    for (int k = in.off[y]; k < in.off[y + 1]; ++k) {
      const int a = std::max(in.runs[k].a, 0), b = std::min(in.runs[k].b, width);
      if (a >= b) continue;
      const int wa = a >> 6, wb = (b - 1) >> 6;
      const std::uint64_t ma = ~std::uint64_t{0} << (a & 63), mb = ~std::uint64_t{0} >> (63 - ((b - 1) & 63));
      if (wa == wb) {
        bits[wa] |= ma & mb;
      } else {
        bits[wa] |= ma;
        for (int w = wa + 1; w < wb; ++w) bits[w] = ~std::uint64_t{0};
        bits[wb] |= mb;
      }
    }
  }
  const int nwords = static_cast<int>(words);
  for (int y = y_begin; y < y_end; ++y) {
    const int r0 = std::max(0, y - R), r1 = std::min(rows - 1, y + R);
    std::fill(acc, acc + words, 0);
    for (int r = r0; r <= r1; ++r) {
      const std::uint64_t* bits = scratch->data() + static_cast<std::size_t>(r) * words;
      for (std::size_t w = 0; w < words; ++w) acc[w] |= bits[w];
    }
    for (int pos = 0; pos < width;) {
      int wi = pos >> 6;  // the next set bit at or after pos
      std::uint64_t w = acc[wi] & (~std::uint64_t{0} << (pos & 63));
      while (w == 0 && ++wi < nwords) w = acc[wi];
      if (w == 0) break;
      const int a = wi * 64 + __builtin_ctzll(w);
      wi = a >> 6;  // the next clear bit after a (bits past width are clear)
      w = ~acc[wi] & (~std::uint64_t{0} << (a & 63));
      while (w == 0 && ++wi < nwords) w = ~acc[wi];
      const int b = w == 0 ? width : std::min(width, wi * 64 + __builtin_ctzll(w));
      out->add(a, b, 0, width);
      pos = b;
    }
    out->end_row();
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
  void bind(const GrayImage* image, const Window& window);
  void evaluate(const std::vector<Span>& spans, const Params& x, bool full, Evaluation* ev);
  // The bound window's row sums (model_centroid's correction re-uses them).
  const RowSums& row_sums() const { return sums_; }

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
  RowSums sums_;  // the bound window (sums_.win), and the constant pixels' cost and light gradient in O(1) per run
  // Grid buffers, row-major gw x gh (60 bytes a cell), reused across evaluations. T1_, TJ_
  // and Rg_ are zero outside the cells an evaluation writes, which it resets before
  // returning.
  std::vector<double> C_, T0_, T1_, Rg_, U_;
  std::array<std::vector<float>, 5> TJ_;  // Jacobian channels after the row pass (full)
  // Room for n band cells (the buffers only grow: no allocation or clearing per evaluation).
  void reserve_band(std::size_t n) {
    if (band_cells_.size() >= n) return;
    band_cells_.resize(2 * n);
    for (auto& d : dC_) d.resize(2 * n);
  }
  // The band cells (grid indices, in row order; the first n_band_ of the buffers) and their
  // coverage derivatives.
  std::size_t n_band_ = 0;
  std::vector<std::size_t> band_cells_;
  std::array<std::vector<float>, 5> dC_;  // float: they feed H (~1e-5 suffices) and g (~1e-7)
  std::vector<int> band_row_;             // band cells of grid row r: [band_row_[r], band_row_[r + 1])
  std::array<std::vector<float>, kNumParams> J_;  // Jacobian rows of the fit cells (full)
  std::vector<double> o0_, o1_;                   // one output run of the column pass
  std::vector<float> kpf_;                        // its local contrast k(p), for the Jacobian
  RowRuns band_, tact_, oact_, inner_, uact_;
  std::vector<std::uint64_t> union_scratch_;  // window_union's
  std::vector<Run> fit_runs_;  // grid index ranges [a, b) of the fit cells written to Rg_
};


}  // namespace circlecal::model_fit_detail

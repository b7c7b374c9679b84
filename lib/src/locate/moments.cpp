// Spatial-moment edge operators: exact masks, Lyvers' straight edge, and the seed's
// circular edge in the signed-curvature parametrisation (see moments.hpp, NOTES.md).
//
// The circular-edge model (rotated frame): grey h on the unit disk plus k on
//   D(c, l) = { x^2 + y^2 <= 1, x >= x_b(y) },  x_b(y) = l + c y^2 / (1 + w),  w = sqrt(1 - c^2 y^2),
// the part of the disk right of an arc of the circle of radius 1/c centred at (l + 1/c, 0).
// The arc meets the unit circle at (cos phi, +-sin phi), cos phi = x* = (c(1+l^2)+2l)/(2(cl+1)).
// When x* >= 0 ("simple" case), D is exactly {|y| <= sin phi, x_b <= x <= sqrt(1-y^2)}.
// When x* < 0 the region also holds whole chords |y| > sin phi; then D(c, l) is the disk minus
// the mirror image (x -> -x) of D(-c, -l), which is a simple case.
// The y integral of the simple case (x integrals analytic) uses y = sin t, which removes the
// square-root singularity of sqrt(1 - y^2) at the limits, and then t = 4 atan(nu), which
// makes everything rational in nu: Gauss-Legendre in nu, no trigonometric calls (see
// eval_simple). The integrand vanishes at the moving limit, so the derivatives in (c, l) need
// no limit terms: d x_b/dl = 1, d x_b/dc = y^2 / (w (1 + w)).
//
// The solver: theta = atan2(M01, M10) (so M'10 >= 0 and rotated +x points to the brighter
// side: k > 0 always, and the sign of c tells which side is convex), then Newton on the two
// ratio equations in (c, l), started from a precomputed inverse table so that one exact
// Newton step normally suffices.

#include "locate/moments.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace circlecal::moments {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------- Gauss-Legendre rules
// N-point Gauss-Legendre rule on [0, 1] (nodes x, weights w).
template <int N>
struct GaussRule {
  std::array<double, N> x{};
  std::array<double, N> w{};
};

template <int N>
GaussRule<N> make_gauss_rule() {
  GaussRule<N> r;
  // P_N(z) by the three-term recurrence, and P_N'(z).
  const auto legendre = [](double z, double* dp) {
    double p0 = 1.0, p1 = z;
    for (int k = 2; k <= N; ++k) {
      const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
      p0 = p1;
      p1 = p2;
    }
    *dp = N * (z * p1 - p0) / (z * z - 1.0);
    return p1;
  };
  for (int i = 0; i < N; ++i) {
    double z = std::cos(kPi * (i + 0.75) / (N + 0.5));
    double dp = 1.0;
    for (int it = 0; it < 100; ++it) {
      const double dz = legendre(z, &dp) / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    legendre(z, &dp);  // the derivative at the converged node, for the weight
    r.x[i] = 0.5 * (1.0 - z);
    r.w[i] = 1.0 / ((1.0 - z * z) * dp * dp);  // 2/((1-z^2)P'^2), halved for [0, 1]
  }
  return r;
}

template <int N>
const GaussRule<N>& gauss_rule() {
  static const GaussRule<N> rule = make_gauss_rule<N>();
  return rule;
}

// ---------------------------------------------------------------- masks
// Integral of u^p v^q over [u0,u1] x [v0,v1] intersected with the unit disk. The u range is
// split where the circle crosses v = v0 or v = v1; on each piece the integrand, after
// u = sin t, is a trigonometric polynomial in t, integrated by 24-point Gauss-Legendre
// (exact to rounding on pieces of length <= pi).
double cell_integral(int p, int q, double u0, double u1, double v0, double v1) {
  u0 = std::max(u0, -1.0);
  u1 = std::min(u1, 1.0);
  if (!(u1 > u0)) return 0.0;
  std::array<double, 6> cuts{};
  int nc = 0;
  cuts[nc++] = u0;
  for (double v : {v0, v1}) {
    if (std::abs(v) < 1.0) {
      const double a = std::sqrt((1.0 - v) * (1.0 + v));
      for (double b : {-a, a})
        if (b > u0 && b < u1) cuts[nc++] = b;
    }
  }
  cuts[nc++] = u1;
  for (int a = 1; a < nc; ++a)  // insertion sort of at most 6 values
    for (int b = a; b > 0 && cuts[b - 1] > cuts[b]; --b) std::swap(cuts[b - 1], cuts[b]);
  const auto& g = gauss_rule<24>();
  double total = 0.0;
  for (int s = 0; s + 1 < nc; ++s) {
    const double ta = std::asin(cuts[s]);
    const double tb = std::asin(cuts[s + 1]);
    const double len = tb - ta;
    if (!(len > 0.0)) continue;
    double acc = 0.0;
    for (int i = 0; i < 24; ++i) {
      const double t = ta + len * g.x[i];
      const double u = std::sin(t);
      const double cs = std::cos(t);  // sqrt(1 - u^2), du = cs dt
      const double hi = std::min(v1, cs);
      const double lo = std::max(v0, -cs);
      if (!(hi > lo)) continue;
      const double vint = (std::pow(hi, q + 1) - std::pow(lo, q + 1)) / (q + 1);
      acc += g.w[i] * std::pow(u, p) * vint * cs;
    }
    total += acc * len;
  }
  return total;
}

std::unique_ptr<MomentMasks> build_masks(int n) {
  auto m = std::make_unique<MomentMasks>();
  m->n = n;
  const std::size_t nn = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
  for (auto* v : {&m->m00, &m->m10, &m->m01, &m->m20, &m->m11, &m->m02}) v->assign(nn, 0.0);
  const double cell = 2.0 / n;
  for (int i = 0; i < n; ++i) {
    const double v0 = -1.0 + i * cell, v1 = -1.0 + (i + 1) * cell;
    for (int j = 0; j < n; ++j) {
      const double u0 = -1.0 + j * cell, u1 = -1.0 + (j + 1) * cell;
      const std::size_t k = static_cast<std::size_t>(i) * n + j;
      m->m00[k] = cell_integral(0, 0, u0, u1, v0, v1);
      m->m10[k] = cell_integral(1, 0, u0, u1, v0, v1);
      m->m01[k] = cell_integral(0, 1, u0, u1, v0, v1);
      m->m20[k] = cell_integral(2, 0, u0, u1, v0, v1);
      m->m11[k] = cell_integral(1, 1, u0, u1, v0, v1);
      m->m02[k] = cell_integral(0, 2, u0, u1, v0, v1);
    }
  }
  return m;
}

// ---------------------------------------------------------------- circular-edge model
// Unit-contrast (k = 1, h = 0) moments of D(c, l) and their derivatives in (c, l).
struct ModelEval {
  double a00 = 0, a10 = 0, a20 = 0, a02 = 0;
  // d*[0] = derivative in c, d*[1] = derivative in l.
  double d00[2] = {0, 0}, d10[2] = {0, 0}, d20[2] = {0, 0}, d02[2] = {0, 0};
};

// Two-lane double vectors: SSE2 where available (every x86-64), else a plain struct.
#if defined(__SSE2__)
using V2 = __m128d;  // GCC/Clang vector type: + - * / work elementwise
inline V2 splat(double a) { return _mm_set1_pd(a); }
inline V2 load2(const double* p) { return _mm_loadu_pd(p); }
inline void store2(double* p, V2 a) { _mm_storeu_pd(p, a); }
inline V2 vsqrt(V2 a) { return _mm_sqrt_pd(a); }
inline double hsum(V2 a) { return _mm_cvtsd_f64(a) + _mm_cvtsd_f64(_mm_unpackhi_pd(a, a)); }
#else
struct V2 {
  double a, b;
};
inline V2 operator+(V2 x, V2 y) { return {x.a + y.a, x.b + y.b}; }
inline V2 operator-(V2 x, V2 y) { return {x.a - y.a, x.b - y.b}; }
inline V2 operator*(V2 x, V2 y) { return {x.a * y.a, x.b * y.b}; }
inline V2 operator/(V2 x, V2 y) { return {x.a / y.a, x.b / y.b}; }
inline V2& operator+=(V2& x, V2 y) { return x = x + y; }
inline V2 splat(double a) { return {a, a}; }
inline V2 load2(const double* p) { return {p[0], p[1]}; }
inline void store2(double* p, V2 x) {
  p[0] = x.a;
  p[1] = x.b;
}
inline V2 vsqrt(V2 x) { return {std::sqrt(x.a), std::sqrt(x.b)}; }
inline double hsum(V2 x) { return x.a + x.b; }
#endif

// Simple case (x* >= 0, xs = x*): y = sin t, t in [-phi, phi], so sqrt(1 - y^2) = cos t and
// the endpoint square root disappears. The integrands are even in t: only [0, phi] is
// integrated. Substituting t = 4 atan(nu) makes sin t, cos t rational in nu
// (cos t + i sin t = (1 + i nu)^4 / (1 + nu^2)^2), so neither phi nor any trigonometric
// function is needed: nu runs over [0, tan(phi/4)], computed algebraically from x*. The poles
// at nu = +-i are far from that short interval (|nu| <= tan(pi/8)), so Gauss-Legendre
// converges as fast as in t. The nodes go through two SIMD lanes at a time.
template <int N>
void eval_simple(double c, double l, ModelEval& out) {
  static_assert(N % 2 == 0, "nodes go in pairs (SIMD lanes)");
  // V = tan(phi/4) = sin(phi/2) / (1 + cos(phi/2)), from the half-angle forms of x* = cos(phi):
  // (1 - x*)/2 = (1-l)(2 - c(1-l)) / (4(1+cl)), (1 + x*)/2 = (1+l)(2 + c(1+l)) / (4(1+cl)),
  // so V = sqrt(a) / (sqrt(den) + sqrt(b)): three independent square roots, one division.
  const double a = (1.0 - l) * (2.0 - c * (1.0 - l));
  const double b = (1.0 + l) * (2.0 + c * (1.0 + l));
  const double den = 4.0 * (1.0 + c * l);
  out = ModelEval{};
  if (!(b > 0.0) || !(den > 0.0)) return;  // cannot happen for x* >= 0, 1 + c l > 0
  const double ap = std::max(a, 0.0);  // a <= 0: x* >= 1, the arc misses the disk: empty region
  const double Z = std::sqrt(den) + std::sqrt(b);
  const double V = std::sqrt(ap) / Z;
  // 1/(1 + nu^2) = Z^2 / (Z^2 + a x^2) for nu = V x: the node divisions need not wait for V.
  const double Z2 = Z * Z;
  const auto& g = gauss_rule<N>();
  const V2 vV = splat(V), vW = splat(4.0 * V), vc = splat(c), vc2 = splat(c * c), vl = splat(l);
  const V2 vZ2 = splat(Z2), va = splat(ap);
  const V2 one = splat(1.0), four = splat(4.0), six = splat(6.0);
  V2 S[12];
  for (V2& acc : S) acc = splat(0.0);
  for (int i = 0; i < N; i += 2) {
    const V2 xi = load2(&g.x[i]);
    const V2 q = vZ2 / (vZ2 + va * (xi * xi));  // 1 / (1 + nu^2)
    const V2 nu = vV * xi;
    const V2 nu2 = nu * nu;
    const V2 q2 = q * q;
    const V2 y = four * nu * (one - nu2) * q2;     // sin t
    const V2 s = (one + nu2 * (nu2 - six)) * q2;   // cos t = sqrt(1 - y^2)
    const V2 W = vW * load2(&g.w[i]) * q * s;      // weight * dy/dnu (= cos t * dt/dnu)
    const V2 y2 = y * y;
    const V2 w = vsqrt(one - vc2 * y2);
    const V2 u = one / (w * (one + w));
    const V2 e = y2 * u;                // d x_b / d c
    const V2 xb = vl + vc * (y2 * w * u);  // l + c y^2 / (1 + w)
    const V2 d = s - xb;
    const V2 Wd = W * d, Wxb = W * xb, Wy2 = W * y2;
    const V2 Wxb2 = Wxb * xb;
    S[0] += W;
    S[1] += Wd;
    S[2] += Wd * (s + xb);
    S[3] += Wd * (s * s + s * xb + xb * xb);
    S[4] += Wy2 * d;
    S[5] += W * e;
    S[6] += Wxb;
    S[7] += Wxb * e;
    S[8] += Wxb2;
    S[9] += Wxb2 * e;
    S[10] += Wy2;
    S[11] += Wy2 * e;
  }
  double r[12];
  for (int j = 0; j < 12; ++j) r[j] = hsum(S[j]);
  out.a00 = 2.0 * r[1];
  out.a10 = r[2];
  out.a20 = (2.0 / 3.0) * r[3];
  out.a02 = 2.0 * r[4];
  out.d00[0] = -2.0 * r[5];
  out.d00[1] = -2.0 * r[0];
  out.d10[0] = -2.0 * r[7];
  out.d10[1] = -2.0 * r[6];
  out.d20[0] = -2.0 * r[9];
  out.d20[1] = -2.0 * r[8];
  out.d02[0] = -2.0 * r[11];
  out.d02[1] = -2.0 * r[10];
}

// Precondition |c| < 1 and 1 + c l > 0 (true for |l| < 1).
template <int N>
void eval_model(double c, double l, ModelEval& out) {
  // sign(x*) = sign(c (1 + l^2) + 2 l), as 2 (1 + c l) > 0.
  if (c * (1.0 + l * l) + 2.0 * l >= 0.0) {
    eval_simple<N>(c, l, out);
    return;
  }
  // D(c, l) = disk minus mirror(D(-c, -l)).
  ModelEval m;
  eval_simple<N>(-c, -l, m);
  out.a00 = kPi - m.a00;
  out.a10 = m.a10;
  out.a20 = 0.25 * kPi - m.a20;
  out.a02 = 0.25 * kPi - m.a02;
  for (int j = 0; j < 2; ++j) {
    out.d00[j] = m.d00[j];
    out.d10[j] = -m.d10[j];
    out.d20[j] = m.d20[j];
    out.d02[j] = m.d02[j];
  }
}

// Solver rule. The integrand is analytic except where w = 0 (sin t = 1/c), which nears the
// real axis as |c| -> 1, so more nodes are used there. Measured against the 64-node rule over
// |l| <= 0.6, the worst error of the ratio equations is 6e-12 (10 nodes, |c| <= 0.45),
// 6e-12 (12 nodes, |c| <= 0.8) and 6e-14 (16 nodes, |c| <= 0.98).
void eval_solver(double c, double l, ModelEval& out) {
  const double ac = std::abs(c);
  if (ac <= 0.45)
    eval_model<10>(c, l, out);
  else if (ac <= 0.8)
    eval_model<12>(c, l, out);
  else
    eval_model<16>(c, l, out);
}

// Ratio equations g1 = (4 A20 - A00)/A10, g2 = (4 A02 - A00)/A10 and their Jacobian in (c, l).
struct Ratios {
  double g1, g2;
  double J[2][2];  // J[i][0] = d g_i / d c, J[i][1] = d g_i / d l
};

inline Ratios ratios(const ModelEval& me) {
  Ratios r;
  const double invD = 1.0 / me.a10;
  r.g1 = (4.0 * me.a20 - me.a00) * invD;
  r.g2 = (4.0 * me.a02 - me.a00) * invD;
  for (int j = 0; j < 2; ++j) {
    r.J[0][j] = ((4.0 * me.d20[j] - me.d00[j]) - r.g1 * me.d10[j]) * invD;
    r.J[1][j] = ((4.0 * me.d02[j] - me.d00[j]) - r.g2 * me.d10[j]) * invD;
  }
  return r;
}

// One damped Newton step for g(c, l) = (F1, F2); false if singular or not finite.
inline bool newton_step(const Ratios& r, double F1, double F2, double& dc, double& dl) {
  const double r1 = r.g1 - F1, r2 = r.g2 - F2;
  const double det = r.J[0][0] * r.J[1][1] - r.J[0][1] * r.J[1][0];
  if (!(std::abs(det) > 1e-12)) return false;  // near-degenerate: (c, l) not identifiable
  const double inv_det = 1.0 / det;
  dc = -(r.J[1][1] * r1 - r.J[0][1] * r2) * inv_det;
  dl = -(r.J[0][0] * r2 - r.J[1][0] * r1) * inv_det;
  if (!std::isfinite(dc) || !std::isfinite(dl)) return false;
  // Damp large steps (far from the solution the linearisation is poor).
  const double big = std::max(std::abs(dc) * 2.0, std::abs(dl) * 4.0);
  if (big > 1.0) {
    dc /= big;
    dl /= big;
  }
  return true;
}

// Coordinates in which the inverse map is nearly the identity. To first order in c,
// f1 = 3l + c(1-l^2)/2 and f2 = -l - (7/10)(1-l^2)c, so p = (1.4 f1 + f2)/3.2 = l and
// q = -(f1 + 3 f2)/1.6 = c(1 - l^2), plus O(c^2).
constexpr double kP1 = 1.4 / 3.2, kP2 = 1.0 / 3.2, kQ1 = -1.0 / 1.6, kQ2 = -3.0 / 1.6;

// The solution (c, l) of the ratio equations as a bicubic Hermite table over (p, q), built
// once (about 1 ms) with the exact model. It only provides the Newton starting point: the
// solver then takes exact steps, and one suffices when the table is within the step tolerance,
// as it is over the table's domain. So the table sets the speed, never the result.
class InverseTable {
 public:
  static constexpr double kPMax = 0.6, kQMax = 0.8, kStep = 1.0 / 32.0;
  static constexpr int kNp = 39, kNq = 52;  // 2 kPMax / kStep + 1, 2 kQMax / kStep + 1 (rounded down)

  InverseTable() {
    // Values and first derivatives (inverse of the exact Jacobian) at every node.
    std::vector<double> dcdq(nodes_.size(), 0.0), dldq(nodes_.size(), 0.0);
    const double det_t = kP1 * kQ2 - kP2 * kQ1;
    for (int i = 0; i < kNp; ++i) {
      const double pp = -kPMax + i * kStep;
      double c = 0.0, l = pp;  // continuation along q
      for (int j = 0; j < kNq; ++j) {
        const double qq = -kQMax + j * kStep;
        // (F1, F2) from (p, q): inverse of the 2x2 map above.
        const double F1 = (kQ2 * pp - kP2 * qq) / det_t, F2 = (-kQ1 * pp + kP1 * qq) / det_t;
        double* v = node(i, j).v;
        Ratios r{};
        bool ok = solve(F1, F2, c, l, r);
        if (!ok) {
          c = qq / (1.0 - pp * pp);
          l = pp;
          ok = solve(F1, F2, c, l, r);
        }
        ok = ok && std::abs(c) < 0.95 && std::abs(l) < 0.95;
        if (!ok) {
          for (int k = 0; k < 8; ++k) v[k] = std::numeric_limits<double>::quiet_NaN();
          c = qq / (1.0 - pp * pp);
          l = pp;
          continue;
        }
        // d(p, q)/d(c, l) = T J with T = [[kP1, kP2], [kQ1, kQ2]]; inverted: d(c, l)/d(p, q).
        const double a = kP1 * r.J[0][0] + kP2 * r.J[1][0], b = kP1 * r.J[0][1] + kP2 * r.J[1][1];
        const double e = kQ1 * r.J[0][0] + kQ2 * r.J[1][0], d = kQ1 * r.J[0][1] + kQ2 * r.J[1][1];
        const double inv = 1.0 / (a * d - b * e);
        v[0] = c;
        v[1] = l;
        v[2] = d * inv * kStep;   // h dc/dp
        v[3] = -e * inv * kStep;  // h dl/dp
        v[4] = -b * inv * kStep;  // h dc/dq
        v[5] = a * inv * kStep;   // h dl/dq
        dcdq[index(i, j)] = v[4];
        dldq[index(i, j)] = v[5];
      }
    }
    // Cross derivatives: differences of h d/dq along p (one-sided at the borders), which is
    // second-order accurate and enters the interpolant multiplied by h^2.
    for (int i = 0; i < kNp; ++i)
      for (int j = 0; j < kNq; ++j) {
        const int i0 = std::max(i - 1, 0), i1 = std::min(i + 1, kNp - 1);
        double* v = node(i, j).v;
        v[6] = (dcdq[index(i1, j)] - dcdq[index(i0, j)]) / (i1 - i0);  // h^2 d2c/dpdq
        v[7] = (dldq[index(i1, j)] - dldq[index(i0, j)]) / (i1 - i0);
        if (!std::isfinite(v[6]) || !std::isfinite(v[7])) v[6] = v[7] = 0.0;
      }
  }

  // (c, l) at (p, q); false outside the table or next to a node without a solution.
  bool lookup(double pp, double qq, double& c, double& l) const {
    const double sp = (pp + kPMax) * (1.0 / kStep), sq = (qq + kQMax) * (1.0 / kStep);
    if (!(sp >= 0.0 && sq >= 0.0 && sp < kNp - 1 && sq < kNq - 1)) return false;
    const int i = static_cast<int>(sp), j = static_cast<int>(sq);
    double Ps[2], Qs[2], Pt[2], Qt[2];
    hermite(sp - i, Ps, Qs);
    hermite(sq - j, Pt, Qt);
    V2 f = splat(0.0);
    for (int a = 0; a < 2; ++a) {
      V2 A = splat(0.0), B = splat(0.0);
      for (int b = 0; b < 2; ++b) {
        const double* v = node(i + a, j + b).v;
        const V2 pt = splat(Pt[b]), qt = splat(Qt[b]);
        A += pt * load2(v) + qt * load2(v + 4);
        B += pt * load2(v + 2) + qt * load2(v + 6);
      }
      f += splat(Ps[a]) * A + splat(Qs[a]) * B;
    }
    double out[2];
    store2(out, f);
    c = out[0];
    l = out[1];
    return std::isfinite(c) && std::isfinite(l);
  }

 private:
  struct alignas(64) Node {
    double v[8];  // lane pairs (c, l): value, h d/dp, h d/dq, h^2 d2/dpdq
  };
  // Cubic Hermite basis on [0, 1]: value weights P0, P1 and slope weights Q0, Q1.
  static void hermite(double s, double P[2], double Q[2]) {
    const double s2 = s * s, s3 = s2 * s;
    P[0] = 2 * s3 - 3 * s2 + 1;
    P[1] = -2 * s3 + 3 * s2;
    Q[0] = s3 - 2 * s2 + s;
    Q[1] = s3 - s2;
  }
  // Newton on the 24-node model (accurate to rounding for |c| < 0.9) to a 1e-13 step; r is the
  // ratio data at the solution.
  static bool solve(double F1, double F2, double& c, double& l, Ratios& r) {
    for (int it = 0; it < 30; ++it) {
      if (!(std::abs(c) < 0.97 && std::abs(l) < 0.97)) return false;
      ModelEval me;
      eval_model<24>(c, l, me);
      if (!(me.a10 > 1e-12)) return false;
      r = ratios(me);
      double dc = 0.0, dl = 0.0;
      if (!newton_step(r, F1, F2, dc, dl)) return false;
      c += dc;
      l += dl;
      if (std::abs(dc) < 1e-13 && std::abs(dl) < 1e-13) return true;
    }
    return false;
  }
  static std::size_t index(int i, int j) { return static_cast<std::size_t>(i) * kNq + j; }
  Node& node(int i, int j) { return nodes_[index(i, j)]; }
  const Node& node(int i, int j) const { return nodes_[index(i, j)]; }
  std::vector<Node> nodes_ = std::vector<Node>(static_cast<std::size_t>(kNp) * kNq);
};

const InverseTable& inverse_table() {
  static const InverseTable table;
  return table;
}

struct Rotated {
  double m00, m10, m20, m02, cos_t, sin_t;
};

// Rotation into the edge frame (eq. 1); cos/sin from (M10, M01) directly.
bool rotate(const Moments& m, Rotated& r) {
  const double rad = std::sqrt(m.m10 * m.m10 + m.m01 * m.m01);
  const double scale = std::abs(m.m00) + std::abs(m.m20) + std::abs(m.m02);
  if (!(rad > 1e-12 * scale) || !std::isfinite(rad) || !std::isfinite(scale)) return false;
  const double ct = m.m10 / rad, st = m.m01 / rad;
  r.cos_t = ct;
  r.sin_t = st;
  r.m00 = m.m00;
  r.m10 = rad;
  r.m20 = ct * ct * m.m20 + 2.0 * ct * st * m.m11 + st * st * m.m02;
  r.m02 = st * st * m.m20 - 2.0 * ct * st * m.m11 + ct * ct * m.m02;
  return true;
}

}  // namespace

// ---------------------------------------------------------------- public API

const MomentMasks& moment_masks(int n) {
  if (n < 3 || n % 2 == 0) throw std::invalid_argument("moment_masks: n must be odd and >= 3");
  static std::mutex mutex;
  static std::map<int, std::unique_ptr<MomentMasks>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(n);
  if (it == cache.end()) it = cache.emplace(n, build_masks(n)).first;
  return *it->second;
}

Moments compute_moments(const GrayImage& image, int x, int y, const MomentMasks& masks) {
  // The masks are even or odd in u and v, so the window is folded into its lower-right
  // quadrant (u >= 0, v >= 0): with a, b, c, d the pixels at (v, u), (v, -u), (-v, u), (-v, -u),
  //   M00, M20, M02 take a + b + c + d,  M10 takes a - b + c - d,
  //   M01 takes a + b - c - d,           M11 takes a - b - c + d.
  // That is a quarter of the multiplications; cells outside the disk are skipped.
  const int n = masks.n;
  const int h = (n - 1) / 2;
  const std::ptrdiff_t stride = image.width;
  const float* centre = image.pixels.data() + static_cast<std::ptrdiff_t>(y) * stride + x;
  const double* w00 = masks.m00.data();
  const double* w10 = masks.m10.data();
  const double* w01 = masks.m01.data();
  const double* w20 = masks.m20.data();
  const double* w11 = masks.m11.data();
  const double* w02 = masks.m02.data();
  double a00 = 0, a10 = 0, a01 = 0, a20 = 0, a11 = 0, a02 = 0;
  // Centre row (v = 0: the M01 and M11 weights vanish).
  {
    const int k0 = h * n + h;
    const double f0 = centre[0];
    a00 += w00[k0] * f0;
    a20 += w20[k0] * f0;
    a02 += w02[k0] * f0;
    for (int du = 1; du <= h; ++du) {
      const double pa = centre[du], pb = centre[-du];
      const double S = pa + pb, X = pa - pb;
      const int k = k0 + du;
      a00 += w00[k] * S;
      a20 += w20[k] * S;
      a02 += w02[k] * S;
      a10 += w10[k] * X;
    }
  }
  for (int dv = 1; dv <= h; ++dv) {
    const float* rp = centre + dv * stride;  // v > 0
    const float* rm = centre - dv * stride;  // v < 0
    const int k0 = (h + dv) * n + h;
    // Centre column (u = 0: the M10 and M11 weights vanish).
    {
      const double pc = rp[0], pd = rm[0];
      const double S = pc + pd, Y = pc - pd;
      a00 += w00[k0] * S;
      a20 += w20[k0] * S;
      a02 += w02[k0] * S;
      a01 += w01[k0] * Y;
    }
    // The row's nonzero cells: they end where the disk does (the masks are symmetric).
    int du_end = h;
    while (du_end > 0 && w00[k0 + du_end] == 0.0) --du_end;
    for (int du = 1; du <= du_end; ++du) {
      const double pa = rp[du], pb = rp[-du], pc = rm[du], pd = rm[-du];
      const double sp = pa + pb, dp = pa - pb, sm = pc + pd, dm = pc - pd;
      const int k = k0 + du;
      const double S = sp + sm;
      a00 += w00[k] * S;
      a20 += w20[k] * S;
      a02 += w02[k] * S;
      a10 += w10[k] * (dp + dm);
      a01 += w01[k] * (sp - sm);
      a11 += w11[k] * (dp - dm);
    }
  }
  Moments m;
  m.m00 = a00;
  m.m10 = a10;
  m.m01 = a01;
  m.m20 = a20;
  m.m11 = a11;
  m.m02 = a02;
  return m;
}

EdgeEstimate lyvers_edge(const Moments& m, int x, int y, int n) {
  EdgeEstimate e;
  e.point_px = Eigen::Vector2d(x, y);
  Rotated r;
  if (!rotate(m, r)) return e;
  e.normal = Eigen::Vector2d(r.cos_t, r.sin_t);
  const double l = (4.0 * r.m20 - r.m00) / (3.0 * r.m10);
  if (!(std::abs(l) < 1.0)) return e;
  const double s = std::sqrt((1.0 - l) * (1.0 + l));
  const double k = 3.0 * r.m10 / (2.0 * s * s * s);
  const double area_right = std::acos(l) - l * s;  // part of the unit disk with x > l
  e.solved = true;
  e.l = l;
  e.k = k;
  e.h = (r.m00 - k * area_right) / kPi;
  e.curvature = 0.0;
  e.cos_phi = l;
  const double rho = 0.5 * n * l;
  e.point_px = Eigen::Vector2d(x + rho * r.cos_t, y + rho * r.sin_t);
  return e;
}

EdgeEstimate circular_edge(const Moments& m, int x, int y, int n, double curvature_guess) {
  EdgeEstimate e;
  e.point_px = Eigen::Vector2d(x, y);
  Rotated r;
  if (!rotate(m, r)) return e;
  e.normal = Eigen::Vector2d(r.cos_t, r.sin_t);
  // Measured ratios (eq. 6, 7): independent of h (4 pi/4 - pi = 0) and of k.
  const double F1 = (4.0 * r.m20 - r.m00) / r.m10;
  const double F2 = (4.0 * r.m02 - r.m00) / r.m10;
  if (!std::isfinite(F1) || !std::isfinite(F2)) return e;

  constexpr double kMaxC = 0.98, kMaxL = 0.99;
  double c = std::isfinite(curvature_guess) ? std::clamp(curvature_guess, -kMaxC, kMaxC) : 0.0;
  double l = 0.0;
  // Starting point: the inverse table (within ~1e-6 of the solution where it is defined), else
  // the curvature guess with Lyvers' l = F1/3 corrected to first order in c (at c = 0,
  // f1 = 3l and df1/dc = (1 - l^2)/2).
  double tc = 0.0, tl = 0.0;
  if (inverse_table().lookup(kP1 * F1 + kP2 * F2, kQ1 * F1 + kQ2 * F2, tc, tl)) {
    c = std::clamp(tc, -kMaxC, kMaxC);
    l = std::clamp(tl, -kMaxL, kMaxL);
  } else {
    const double l_lyvers = F1 / 3.0;
    l = std::clamp((F1 - 0.5 * c * (1.0 - l_lyvers * l_lyvers)) / 3.0, -kMaxL, kMaxL);
  }

  // Newton on the exact model. A step below kStepTol ends it: the error after that step is of
  // order step^2 (quadratic convergence), far below the quadrature's 1e-11.
  constexpr double kStepTol = 2e-6;
  constexpr int kMaxIter = 8;
  ModelEval me;
  bool converged = false;
  double dc = 0.0, dl = 0.0;
  for (int it = 0; it < kMaxIter; ++it) {
    eval_solver(c, l, me);
    if (!(me.a10 > 1e-14)) break;
    if (!newton_step(ratios(me), F1, F2, dc, dl)) break;
    const double c_new = std::clamp(c + dc, -kMaxC, kMaxC);
    const double l_new = std::clamp(l + dl, -kMaxL, kMaxL);
    dc = c_new - c;
    dl = l_new - l;
    c = c_new;
    l = l_new;
    if (std::abs(dc) < kStepTol && std::abs(dl) < kStepTol) {
      converged = true;
      break;
    }
  }
  if (!converged || !(std::abs(c) < kMaxC) || !(std::abs(l) < kMaxL)) return e;
  // k from M'10 (eq. 3) and h from M'00 (eq. 2), with the last evaluation moved to the final
  // (c, l) to first order (error of order step^2).
  const double a10 = me.a10 + me.d10[0] * dc + me.d10[1] * dl;
  const double a00 = me.a00 + me.d00[0] * dc + me.d00[1] * dl;
  const double k = r.m10 / a10;
  const double h = (r.m00 - k * a00) * (1.0 / kPi);
  if (!std::isfinite(k) || !std::isfinite(h)) return e;
  const double xs = (c * (1.0 + l * l) + 2.0 * l) / (2.0 * (c * l + 1.0));  // cos(phi)
  e.solved = true;
  e.l = l;
  e.k = k;
  e.h = h;
  e.curvature = c;
  e.cos_phi = std::clamp(xs, -1.0, 1.0);
  // The arc crosses the rotated x axis at x' = l: eq. (10) with the plus sign.
  const double rho = 0.5 * n * l;
  e.point_px = Eigen::Vector2d(x + rho * r.cos_t, y + rho * r.sin_t);
  return e;
}

bool edge_accepted(const EdgeEstimate& e, int n, double min_contrast) {
  return e.solved && std::abs(e.k) > min_contrast && std::abs(e.l) < std::sqrt(2.0) / n &&
         e.point_px.allFinite();
}

Moments circular_edge_model_moments(double curvature, double l, double h, double k) {
  Moments m;
  if (!(std::abs(curvature) < 1.0) || !(1.0 + curvature * l > 0.0)) {
    // Outside the model (the arc must be a graph over |y| <= 1: |c| < 1, and 1 + c l > 0).
    const double nan = std::numeric_limits<double>::quiet_NaN();
    m.m00 = m.m10 = m.m01 = m.m20 = m.m11 = m.m02 = nan;
    return m;
  }
  // 40 nodes: rounding-level accuracy (~1e-15 in the ratios) for |c| <= 0.98.
  ModelEval me;
  eval_model<40>(curvature, l, me);
  m.m00 = h * kPi + k * me.a00;
  m.m10 = k * me.a10;
  m.m01 = 0.0;
  m.m20 = h * 0.25 * kPi + k * me.a20;
  m.m11 = 0.0;
  m.m02 = h * 0.25 * kPi + k * me.a02;
  return m;
}

}  // namespace circlecal::moments

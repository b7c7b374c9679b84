// "model_fit": least-squares fit of the exact area-sampled ellipse model
//
//   I(x, y) = h + k * coverage(c, A; pixel (x, y))
//
// over the pixels of a window around the dot. The ellipse is the unit disk mapped by the
// symmetric positive-definite matrix A = [[s11, s12], [s12, s22]] and shifted by c, so the
// seven parameters are (cx, cy, s11, s12, s22, h, k). This parametrisation has no angle: it
// is smooth and well conditioned through the circle (s12 = 0, s11 = s22), where an
// (a, b, θ) parametrisation loses θ. Every ellipse has exactly one such A: any B with
// ellipse B·disk has the polar decomposition B = P U (P SPD, U orthogonal) and U·disk = disk.
//
// Fit pixels: the disc inscribed in the square window (half-size window_scale * r + 2 px
// around the hint), minus "clutter" (pixels well outside the fitted ellipse that look like
// dot, e.g. the neighbours of a dense grid; see clutter_mask). LocateResult::edge_points
// holds the number of boundary-band pixels of the final fit.
//
// Levenberg-Marquardt on the 7x7 normal equations, written with Eigen. Pixels fully inside
// or outside the ellipse (cheap bounding tests in the unit-disk frame) only contribute to
// h and k; the boundary band gets the exact coverage and its analytic derivatives (boundary
// integrals, synth/ellipse_coverage.cpp). For white Gaussian noise the least-squares fit of
// the exact model is the maximum-likelihood estimate, which reaches the Cramér-Rao bound.

#include "locate/locators.hpp"
#include "synth/coverage.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace circlecal {

namespace {

constexpr double kPi = 3.14159265358979323846;

using Vec7 = Eigen::Matrix<double, 7, 1>;
using Mat7 = Eigen::Matrix<double, 7, 7>;

enum Param { kCx = 0, kCy, kS11, kS12, kS22, kH, kK };

// A run of fit pixels in row y.
struct Span {
  int y = 0;
  int x_begin = 0;
  int x_end = 0;  // exclusive
};

struct Evaluation {
  double cost = 0.0;
  Mat7 H = Mat7::Zero();  // J^T J
  Vec7 g = Vec7::Zero();  // J^T r
  int boundary_pixels = 0;
};

Eigen::Matrix2d matrix_of(const Vec7& x) {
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

bool spd(const Vec7& x) {
  return x[kS11] > 0.0 && x[kS22] > 0.0 && x[kS11] * x[kS22] - x[kS12] * x[kS12] > 0.0 && x.allFinite();
}

// Cost and normal equations of the model at x over the spans.
void evaluate(const GrayImage& image, const std::vector<Span>& spans, const Vec7& x, bool want_normal,
              Evaluation* ev) {
  const Eigen::Matrix2d A = matrix_of(x);
  const Eigen::Matrix2d M = A.inverse();
  const Eigen::Vector2d c(x[kCx], x[kCy]);
  const double h = x[kH];
  const double k = x[kK];
  const Eigen::Vector2d m1 = M.col(0);
  // Bounding circle of a mapped pixel: fully outside if |q| >= 1 + rho, inside if <= 1 - rho.
  const double rho =
      0.5 * std::sqrt(std::max((M.col(0) + M.col(1)).squaredNorm(), (M.col(0) - M.col(1)).squaredNorm()));
  const double out2 = (1.0 + rho) * (1.0 + rho);
  const double in2 = rho < 1.0 ? (1.0 - rho) * (1.0 - rho) : -1.0;

  double cost = 0.0;
  double n_out = 0.0, res_out = 0.0, n_in = 0.0, res_in = 0.0;
  Mat7 H = Mat7::Zero();
  Vec7 g = Vec7::Zero();
  int boundary = 0;
  Eigen::Vector2d dc;
  Eigen::Matrix2d dA;
  Vec7 j;
  for (const Span& s : spans) {
    const float* row = image.pixels.data() + static_cast<std::size_t>(s.y) * image.width;
    Eigen::Vector2d q = M * (Eigen::Vector2d(s.x_begin, s.y) - c);
    for (int px = s.x_begin; px < s.x_end; ++px, q += m1) {
      const double obs = row[px];
      const double r2 = q.squaredNorm();
      if (r2 >= out2) {
        const double res = h - obs;
        cost += res * res;
        n_out += 1.0;
        res_out += res;
      } else if (r2 <= in2) {
        const double res = h + k - obs;
        cost += res * res;
        n_in += 1.0;
        res_in += res;
      } else {
        const double cov =
            coverage::detail::ellipse_coverage_unit_frame(q, M, A, want_normal ? &dc : nullptr, want_normal ? &dA : nullptr);
        const double res = h + k * cov - obs;
        cost += res * res;
        if (want_normal) {
          j << k * dc.x(), k * dc.y(), k * dA(0, 0), k * (dA(0, 1) + dA(1, 0)), k * dA(1, 1), 1.0, cov;
          H.selfadjointView<Eigen::Upper>().rankUpdate(j);
          g.noalias() += res * j;
        }
        ++boundary;
      }
    }
  }
  ev->cost = cost;
  ev->boundary_pixels = boundary;
  if (!want_normal) return;
  H(kH, kH) += n_out + n_in;
  H(kH, kK) += n_in;
  H(kK, kK) += n_in;
  g[kH] += res_out + res_in;
  g[kK] += res_in;
  ev->H = H.selfadjointView<Eigen::Upper>();
  ev->g = g;
}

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

// The square window and the disc of fit pixels inscribed in it.
struct Window {
  int x0, y0, x1, y1;  // inclusive square
  double cx, cy;       // disc centre (the hint)
  double radius2;      // disc radius squared
};

// Runs of disc pixels, skipping those flagged in `excluded` (square-sized, row-major).
std::vector<Span> disc_spans(const Window& w, const std::vector<std::uint8_t>* excluded) {
  std::vector<Span> spans;
  const int side = w.x1 - w.x0 + 1;
  for (int y = w.y0; y <= w.y1; ++y) {
    const double dy = y - w.cy;
    const double rem = w.radius2 - dy * dy;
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

// Flags pixels of the square that belong to something else than the dot and its background,
// typically neighbouring dots of a grid: more than 3 px outside the ellipse of x and, averaged
// over 3x3 (robust to noise), more than halfway from the background grey to the dot grey.
// The flags are then dilated by 2 px (the neighbour's own edge) within the same far zone.
void clutter_mask(const GrayImage& image, const Window& w, const Vec7& x, std::vector<std::uint8_t>* mask) {
  const int side = w.x1 - w.x0 + 1;
  const std::size_t n = static_cast<std::size_t>(side) * side;
  mask->assign(n, 0);
  const Eigen::Matrix2d M = matrix_of(x).inverse();
  const Eigen::Vector2d c(x[kCx], x[kCy]);
  const SymEigen e = sym_eigen(x[kS11], x[kS12], x[kS22]);
  // |M v| >= |v| / a, so unit-frame distance 3 / b beyond the unit circle is >= 3 px outside.
  const double far_u = 1.0 + 3.0 / std::max(e.small, 0.5);
  const double dilated_u = 1.0 + 1.0 / std::max(e.small, 0.5);
  std::vector<float> v(n);
  std::vector<std::uint8_t> far(n);
  for (int y = w.y0; y <= w.y1; ++y) {
    for (int px = w.x0; px <= w.x1; ++px) {
      const std::size_t i = static_cast<std::size_t>(y - w.y0) * side + (px - w.x0);
      v[i] = static_cast<float>((image.at(px, y) - x[kH]) / x[kK]);
      const double d2 = (M * (Eigen::Vector2d(px, y) - c)).squaredNorm();
      far[i] = d2 > far_u * far_u ? 2 : (d2 > dilated_u * dilated_u ? 1 : 0);
    }
  }
  std::vector<std::uint8_t> seed(n, 0);
  bool any = false;
  for (int r = 1; r + 1 < side; ++r) {
    for (int q = 1; q + 1 < side; ++q) {
      const std::size_t i = static_cast<std::size_t>(r) * side + q;
      if (far[i] != 2) continue;
      float sum = 0.0f;
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dq = -1; dq <= 1; ++dq) sum += v[i + static_cast<std::ptrdiff_t>(dr) * side + dq];
      }
      if (sum > 4.5f) {
        seed[i] = 1;
        any = true;
      }
    }
  }
  if (!any) return;
  for (int r = 0; r < side; ++r) {
    for (int q = 0; q < side; ++q) {
      const std::size_t i = static_cast<std::size_t>(r) * side + q;
      if (!far[i]) continue;
      bool hit = false;
      for (int dr = std::max(0, r - 2); dr <= std::min(side - 1, r + 2) && !hit; ++dr) {
        for (int dq = std::max(0, q - 2); dq <= std::min(side - 1, q + 2); ++dq) {
          if (seed[static_cast<std::size_t>(dr) * side + dq]) {
            hit = true;
            break;
          }
        }
      }
      (*mask)[i] = hit ? 1 : 0;
    }
  }
}

// Levenberg-Marquardt from *x. Converged when a step changes no geometry parameter by more
// than 1% of its standard error (estimated from the residual) or 1e-9 px. A mis-specified
// model (a blurred dot: large residuals) converges only linearly, sometimes slowly; when the
// iterations run out there, the fit counts as converged if its last steps were below
// kSettledPx (the remaining drift is then ~1e-3 px, far below the model error itself).
constexpr double kSettledPx = 2e-4;
template <typename OutOfBounds>
bool levenberg_marquardt(const GrayImage& image, const std::vector<Span>& spans, const OutOfBounds& out_of_bounds,
                         int max_iterations, Vec7* x_io, Evaluation* ev_out) {
  Vec7 x = *x_io;
  std::size_t n_pixels = 0;
  for (const Span& s : spans) n_pixels += static_cast<std::size_t>(s.x_end - s.x_begin);
  Evaluation ev;
  evaluate(image, spans, x, true, &ev);
  const auto tolerances = [&](const Evaluation& e) {
    const double sigma2 = e.cost / std::max<double>(1.0, static_cast<double>(n_pixels) - 7.0);
    const Mat7 cov = e.H.ldlt().solve(Mat7::Identity());
    Eigen::Matrix<double, 5, 1> tol;
    for (int i = 0; i < 5; ++i) {
      const double se = std::sqrt(std::max(0.0, sigma2 * cov(i, i)));
      tol[i] = std::isfinite(se) ? std::max(1e-9, 1e-2 * se) : 1e-9;
    }
    return tol;
  };
  Eigen::Matrix<double, 5, 1> tol = tolerances(ev);
  double lambda = 1e-6;
  bool converged = false;
  double last_accepted_step = std::numeric_limits<double>::infinity();
  for (int it = 0; it < max_iterations && !converged; ++it) {
    Mat7 Hd = ev.H;
    for (int i = 0; i < 7; ++i) Hd(i, i) += lambda * std::max(ev.H(i, i), 1e-12);
    const Vec7 delta = Hd.ldlt().solve(-ev.g);
    if (!delta.allFinite()) {
      lambda *= 10.0;
      if (lambda > 1e12) break;
      continue;
    }
    const bool small = (delta.head<5>().cwiseAbs().array() < tol.array()).all();
    const Vec7 x_new = x + delta;
    bool accepted = false;
    if (!out_of_bounds(x_new)) {
      Evaluation ev_new;
      evaluate(image, spans, x_new, true, &ev_new);
      if (std::isfinite(ev_new.cost) && ev_new.cost <= ev.cost) {
        x = x_new;
        ev = ev_new;
        accepted = true;
        last_accepted_step = delta.head<5>().cwiseAbs().maxCoeff();
        lambda = std::max(lambda * 0.1, 1e-12);
        if (!small) tol = tolerances(ev);
      }
    }
    if (small) {
      converged = true;  // accepted or not, the minimum is within tolerance of x
    } else if (!accepted) {
      lambda *= 10.0;
      if (lambda > 1e12) break;
    }
  }
  if (!converged && lambda <= 1e-3 && last_accepted_step < kSettledPx) converged = true;
  *x_io = x;
  *ev_out = ev;
  return converged;
}

LocateResult fail(LocateStatus status, std::string message) {
  LocateResult r;
  r.status = status;
  r.message = std::move(message);
  return r;
}

class ModelFitLocator final : public Locator {
 public:
  explicit ModelFitLocator(const LocatorOptions& options) : options_(options) {}
  std::string_view name() const override { return "model_fit"; }
  LocateResult locate(const GrayImage& image, const DotHint& hint) const override;

 private:
  LocatorOptions options_;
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
  const int half = static_cast<int>(std::ceil(std::max(scale * r0 + 2.0, r0 + 3.0)));
  const double hcx = hint.center_px.x();
  const double hcy = hint.center_px.y();
  const long icx = std::lround(hcx);
  const long icy = std::lround(hcy);
  if (icx - half < 0 || icy - half < 0 || icx + half >= image.width || icy + half >= image.height) {
    return fail(LocateStatus::touches_border, "the fit window leaves the image");
  }
  const int x0 = static_cast<int>(icx) - half, x1 = static_cast<int>(icx) + half;
  const int y0 = static_cast<int>(icy) - half, y1 = static_cast<int>(icy) + half;
  for (int y = y0; y <= y1; ++y) {
    const float* row = image.pixels.data() + static_cast<std::size_t>(y) * image.width;
    for (int x = x0; x <= x1; ++x) {
      if (!std::isfinite(row[x])) return fail(LocateStatus::invalid_input, "non-finite pixel in the window");
    }
  }

  // ---- Fit pixels: the disc of radius `half` around the hint, inside the square (the
  // square's corners are where neighbouring dots of a grid intrude first).
  const Window win{x0, y0, x1, y1, hcx, hcy, static_cast<double>(half) * half};
  std::vector<Span> spans = disc_spans(win, nullptr);

  // ---- Robust grey levels: median of the outer ring (background) and of the inner disk.
  std::vector<double> ring, inner;
  const double ring_r = 1.25 * r0 + 1.0;
  const double inner_r = 0.5 * r0;
  for (const Span& s : spans) {
    for (int x = s.x_begin; x < s.x_end; ++x) {
      const double d2 = (x - hcx) * (x - hcx) + (s.y - hcy) * (s.y - hcy);
      if (d2 >= ring_r * ring_r) ring.push_back(image.at(x, s.y));
      else if (d2 <= inner_r * inner_r) inner.push_back(image.at(x, s.y));
    }
  }
  if (ring.empty() || inner.empty()) return fail(LocateStatus::invalid_input, "window too small");
  const double h0 = median(&ring);
  const double k0 = median(&inner) - h0;
  if (!(std::abs(k0) >= options_.min_contrast)) {
    return fail(LocateStatus::no_contrast, "dot and background greys differ by less than min_contrast");
  }
  if ((hint.polarity == Polarity::dark && k0 > 0.0) || (hint.polarity == Polarity::light && k0 < 0.0)) {
    return fail(LocateStatus::no_contrast, "the dot's polarity is the opposite of the hint's");
  }

  // ---- Initial geometry from the area moments of (I - h0) / k0; the hint if they are off.
  Vec7 x;
  x << hcx, hcy, r0, 0.0, r0, h0, k0;
  {
    double m0 = 0.0, mx = 0.0, my = 0.0;
    for (const Span& s : spans) {
      for (int px = s.x_begin; px < s.x_end; ++px) {
        const double w = (image.at(px, s.y) - h0) / k0;
        m0 += w;
        mx += w * (px - hcx);
        my += w * (s.y - hcy);
      }
    }
    if (m0 > 0.0) {
      mx /= m0;
      my /= m0;
      Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
      for (const Span& s : spans) {
        for (int px = s.x_begin; px < s.x_end; ++px) {
          const double w = (image.at(px, s.y) - h0) / k0;
          const double dx = px - hcx - mx, dy = s.y - hcy - my;
          C(0, 0) += w * dx * dx;
          C(0, 1) += w * dx * dy;
          C(1, 1) += w * dy * dy;
        }
      }
      C = C / m0 + Eigen::Matrix2d::Identity() / 12.0;  // + each pixel's own second moment
      const SymEigen e = sym_eigen(C(0, 0), C(0, 1), C(1, 1));
      if (e.small > 0.0) {
        // Uniform ellipse: C = A A^T / 4, so A's semi-axes are 2 sqrt(eigenvalues of C).
        const double a0 = 2.0 * std::sqrt(e.large), b0 = 2.0 * std::sqrt(e.small);
        const bool plausible = std::hypot(mx, my) < 0.5 * r0 && b0 > 0.5 * r0 && a0 < 2.0 * r0 &&
                               std::abs(m0 / (kPi * a0 * b0) - 1.0) < 0.3;
        if (plausible) {
          const double cs = std::cos(e.angle), sn = std::sin(e.angle);
          x[kCx] = hcx + mx;
          x[kCy] = hcy + my;
          x[kS11] = a0 * cs * cs + b0 * sn * sn;
          x[kS12] = (a0 - b0) * cs * sn;
          x[kS22] = a0 * sn * sn + b0 * cs * cs;
        }
      }
    }
  }

  // ---- Levenberg-Marquardt, on the disc minus clutter (parts of other dots: see
  // clutter_mask). The mask depends on the geometry, so the first fit uses the whole disc,
  // and the fit is repeated while the mask from its result changes (in practice at most
  // once, and only when something intrudes, e.g. the neighbours in a dense grid).
  const auto out_of_bounds = [&](const Vec7& p) {
    if (!spd(p)) return true;
    if (std::hypot(p[kCx] - hcx, p[kCy] - hcy) > r0) return true;
    const SymEigen e = sym_eigen(p[kS11], p[kS12], p[kS22]);
    return e.small <= 0.5 || e.large > 3.0 * r0;
  };
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(x1 - x0 + 1) * static_cast<std::size_t>(y1 - y0 + 1), 0);
  std::vector<std::uint8_t> new_mask;
  Evaluation ev;
  bool converged = false;
  for (int round = 0; round < 3; ++round) {
    converged = levenberg_marquardt(image, spans, out_of_bounds, std::max(1, options_.max_iterations), &x, &ev);
    if (!converged || out_of_bounds(x)) break;
    clutter_mask(image, win, x, &new_mask);
    if (new_mask == mask) break;
    mask.swap(new_mask);
    spans = disc_spans(win, &mask);
  }

  if (!converged || out_of_bounds(x) || !x.allFinite()) {
    LocateResult r = fail(LocateStatus::did_not_converge,
                          converged ? "the fit ran away from the hint" : "the fit did not converge");
    return r;
  }
  const double k = x[kK];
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
  LocateResult r;
  r.status = LocateStatus::ok;
  r.center_px = Eigen::Vector2d(x[kCx], x[kCy]);
  r.radius_px = std::sqrt(a * b);
  r.ellipse.center_px = r.center_px;
  r.ellipse.semi_axis_a_px = a;
  r.ellipse.semi_axis_b_px = b;
  r.ellipse.angle_rad = angle;
  r.polarity = k < 0.0 ? Polarity::dark : Polarity::light;
  r.contrast = std::abs(k);
  r.edge_points = ev.boundary_pixels;
  if (!r.center_px.allFinite() || !std::isfinite(r.radius_px) || !std::isfinite(angle)) {
    return fail(LocateStatus::did_not_converge, "non-finite fit");
  }
  return r;
}

}  // namespace

std::unique_ptr<Locator> make_model_fit_locator(const LocatorOptions& options) {
  return std::make_unique<ModelFitLocator>(options);
}

}  // namespace circlecal

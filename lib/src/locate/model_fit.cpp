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

#include "locate/common.hpp"
#include "locate/locators.hpp"
#include "locate/model_fit_centroid.hpp"
#include "locate/model_fit_mask.hpp"
#include "locate/model_fit_solver.hpp"
#include "locate/model_fit_start.hpp"
#include "util/finite.hpp"
#include "util/row_extrema.hpp"
#include "util/stats.hpp"

namespace circlecal {

namespace {

using namespace model_fit_detail;

constexpr double kAffineLightMinSemiAxisPx = 4.0;
// model_centroid takes the predicted stop on dots blurred at least this much (px), see below.
constexpr double kCentroidPredictedSigma = 0.3;
using locate_detail::fail;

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
      if (!util::all_finite(row + search.x0, search.x1 - search.x0 + 1)) {
        return fail(LocateStatus::invalid_input, "non-finite pixel in the window");
      }
      lo = util::min_of(row, search.x0, search.x1 + 1, lo);
      hi = util::max_of(row, search.x0, search.x1 + 1, hi);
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
      thread_local std::vector<double> bg, fg;  // per-thread scratch: no allocation per dot
      bg.clear();
      fg.clear();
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
      h0 = util::median(&bg);
      // The upper quartile of the contrast dark ? h0 - v : v - h0, from the greys' own order
      // (h0 - v falls as v rises: its rank i is the greys' rank n - 1 - i), signed as the
      // dot's contrast k (negative for a dark dot): v - h0 either way.
      const std::size_t q = util::quantile_rank(fg.size(), 0.75);
      const double v_q = util::rank_value(&fg, dark ? fg.size() - 1 - q : q);
      k0 = v_q - h0;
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
  // The light's slopes need a dot of some size to be told from its geometry: on a dot of a
  // few pixels they trade off against the centre (and a gradient across it is negligible).
  // The light (LocatorOptions::light). The tied light (one gain on background and contrast)
  // keeps a bent dot's outline out of the light's slopes where the background ring pins the
  // gain (dark dots on a bright board: bias_bench's strong-lens scene 0.0043 -> 0.0016 px),
  // but it left rig_bench's translations worse on all 7 scenes, so affine stays the default
  // (docs/bias_model.md).
  LightModel light = options_.light;
  if (b0 < kAffineLightMinSemiAxisPx) light = LightModel::even;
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
    // The fit stops on a predicted last step (one evaluation fewer, the centre within
    // ~2e-5 px of the full fit's). model_centroid does so only on a blurred dot (σ(t) >=
    // kCentroidPredictedSigma): its correction's pixel sets (band and ring, from the geometry
    // and σ(t)) are discontinuous in the fit, and σ(t) = (-1/(2 ln t))^½ is steep near t = 0,
    // where a sharp dot's t converges; there the stop moved 2 of the 192 dots of
    // bench/locator_check by 2e-4 px.
    std::vector<std::uint8_t> mask, new_mask;
    build_mask(image, win, x, &mask);
    spans = disc_spans(win, mask);
    model.bind(&image, win);
    Curvature curvature;  // carried from a fit to its refit
    for (int round = 0; round < 3; ++round) {
      converged = levenberg_marquardt(&model, spans, out_of_bounds, std::max(1, options_.max_iterations),
                                      light, centroid_ ? kCentroidPredictedSigma : 0.0, &x, &ev, &curvature);
      if (!converged || out_of_bounds(x)) break;
      build_mask(image, win, x, &new_mask);
      if (new_mask == mask) break;
      // A change outside the fit disc (the window's corners) leaves the fit's pixels as
      // they are: no refit.
      std::vector<Span> new_spans = disc_spans(win, new_mask);
      if (new_spans == spans) break;
      mask.swap(new_mask);
      spans.swap(new_spans);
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
    if (centroid_correction(image, x, model.row_sums(), spans, &delta) && delta.norm() < 0.5) r.center_px += delta;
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

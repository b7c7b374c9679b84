#include "locate/common.hpp"
#include "util/finite.hpp"
#include "util/row_extrema.hpp"
#include "util/stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace circlecal::locate_detail {

LocateResult fail(LocateStatus status, std::string message) {
  LocateResult r;
  r.status = status;
  r.message = std::move(message);
  return r;
}

LocateResult circle_result(const Eigen::Vector2d& center_px, double radius_px, const DotLevels& levels) {
  LocateResult r;
  r.status = LocateStatus::ok;
  r.center_px = center_px;
  r.radius_px = radius_px;
  r.ellipse = {center_px, radius_px, radius_px, 0.0};
  r.polarity = levels.polarity;
  r.contrast = levels.contrast();
  return r;
}

std::optional<LocateResult> prepare(const GrayImage& image, const DotHint& hint, const LocatorOptions& options,
                                    int extra_px, Window* window, DotLevels* levels) {
  if (auto failure = check_input(image, hint, options, extra_px, window)) return failure;
  *levels = estimate_levels(image, hint);
  if (levels->contrast() < options.min_contrast)
    return fail(LocateStatus::no_contrast, "dot and background differ by less than min_contrast");
  return std::nullopt;
}

std::optional<LocateResult> check_input(const GrayImage& image, const DotHint& hint, const LocatorOptions& options,
                                        int extra_px, Window* window) {
  std::string why;
  if (!options.IsValid(&why)) return fail(LocateStatus::invalid_input, why);
  if (image.empty() || image.pixels.size() != static_cast<std::size_t>(image.width) * image.height)
    return fail(LocateStatus::invalid_input, "empty image");
  if (!std::isfinite(hint.center_px.x()) || !std::isfinite(hint.center_px.y()) || !std::isfinite(hint.radius_px))
    return fail(LocateStatus::invalid_input, "non-finite hint");
  if (hint.radius_px < 1.5 || hint.radius_px > 4000.0)
    return fail(LocateStatus::invalid_input, "hint radius outside 1.5..4000 px");
  const int half = static_cast<int>(std::ceil(options.window_scale * hint.radius_px)) + extra_px;
  const int cx = static_cast<int>(std::lround(hint.center_px.x()));
  const int cy = static_cast<int>(std::lround(hint.center_px.y()));
  // The window is clipped to the image: only a dot whose own outline is cut is refused,
  // here when its core is, and after the fit by check_outline_inside.
  const int core = static_cast<int>(std::ceil(0.5 * hint.radius_px)) + 1;
  if (cx - core < 0 || cy - core < 0 || cx + core >= image.width || cy + core >= image.height)
    return fail(LocateStatus::touches_border, "the hinted dot is cut by the image border");
  Window w{std::max(0, cx - half), std::max(0, cy - half), std::min(image.width - 1, cx + half),
           std::min(image.height - 1, cy + half)};
  bool finite = true;
  for (int y = w.y0; y <= w.y1; ++y) {
    finite &= util::all_finite(image.pixels.data() + static_cast<std::size_t>(y) * image.width + w.x0, w.x1 - w.x0 + 1);
  }
  if (!finite) return fail(LocateStatus::invalid_input, "non-finite pixel near the dot");
  *window = w;
  return std::nullopt;
}

std::optional<LocateResult> check_outline_inside(const GrayImage& image, const Ellipse& outline, double margin_px) {
  const double c = std::cos(outline.angle_rad), s = std::sin(outline.angle_rad);
  const double a = outline.semi_axis_a_px, b = outline.semi_axis_b_px;
  const double ex = std::sqrt(a * a * c * c + b * b * s * s) + margin_px;
  const double ey = std::sqrt(a * a * s * s + b * b * c * c) + margin_px;
  const Eigen::Vector2d& p = outline.center_px;
  // Pixel centres at integers: the image covers [-0.5, width - 0.5].
  if (!(p.x() - ex >= -0.5 && p.y() - ey >= -0.5 && p.x() + ex <= image.width - 0.5 && p.y() + ey <= image.height - 0.5))
    return fail(LocateStatus::touches_border, "the dot's outline (with its blur and 2 px of background) is cut by the image border");
  return std::nullopt;
}

namespace {
// The 3x3 Sobel operator on pixels [ia, ib] of a row (up, mid, down: the rows above, at
// and below it): gradient and squared magnitude. A function of its own so that the loop
// vectorises (inline in sobel_edge_pixels, it does not).
void sobel_row(const float* up, const float* mid, const float* down, float* __restrict__ ox, float* __restrict__ oy,
               float* __restrict__ om, int ia, int ib) {
  for (int i = ia; i <= ib; ++i) {
    const float sx = (up[i + 1] + 2.0f * mid[i + 1] + down[i + 1]) - (up[i - 1] + 2.0f * mid[i - 1] + down[i - 1]);
    const float sy = (down[i - 1] + 2.0f * down[i] + down[i + 1]) - (up[i - 1] + 2.0f * up[i] + up[i + 1]);
    ox[i] = sx;
    oy[i] = sy;
    om[i] = sx * sx + sy * sy;
  }
}

// The columns k in [k0, k1] (the pixels x = x_origin + k step of a row) whose computed
// squared distance (x - cx)^2 + dy2 is <= t (strict: < t), as [*ka, *kb] (*ka > *kb: none).
// It falls and then rises along the row, so they are an interval: bounds from a square
// root, a column wider on each side, then narrowed by the test itself.
void row_chord(double cx, double dy2, int x_origin, int step, int k0, int k1, double t, bool strict, int* ka,
               int* kb) {
  *ka = k0;
  *kb = k0 - 1;
  if (t - dy2 < 0.0) return;
  const double s = std::sqrt(t - dy2);
  const auto pass = [&](int k) {
    const double dx = (x_origin + k * step) - cx;
    const double d2 = dx * dx + dy2;
    return strict ? d2 < t : d2 <= t;
  };
  int a = std::max(k0, static_cast<int>(std::floor((cx - s - x_origin) / step)) - 1);
  int b = std::min(k1, static_cast<int>(std::ceil((cx + s - x_origin) / step)) + 1);
  while (a <= b && !pass(a)) ++a;
  while (b >= a && !pass(b)) --b;
  *ka = a;
  *kb = b;
}

// The element of rank size / 2 (the upper median); 0 when empty.
double median(std::vector<float>* v) { return v->empty() ? 0.0 : util::rank_value(v, v->size() / 2); }
}  // namespace

DotLevels estimate_levels(const GrayImage& image, const DotHint& hint) {
  // Per-thread scratch: no allocation per dot.
  thread_local std::vector<float> inner, ring;
  inner.clear();
  ring.clear();
  const double r = hint.radius_px;
  const double inner_r2 = 0.25 * r * r;
  const double ring_lo2 = (1.3 * r + 1.0) * (1.3 * r + 1.0), ring_hi2 = (1.55 * r + 1.5) * (1.55 * r + 1.5);
  const int half = static_cast<int>(std::ceil(1.55 * r)) + 2;
  const int cx = static_cast<int>(std::lround(hint.center_px.x()));
  const int cy = static_cast<int>(std::lround(hint.center_px.y()));
  // Medians need no more than a few hundred samples: every other pixel for larger dots.
  const int step = r > 12.0 ? 2 : 1;
  // A row's samples are the columns xs + k step, k in [0, kn]; the inner disk's and the
  // ring's are intervals of them (row_chord), and only they are read.
  const int xs = std::max(0, cx - half);
  const int kn = (std::min(image.width - 1, cx + half) - xs) / step;
  for (int y = std::max(0, cy - half); y <= std::min(image.height - 1, cy + half); y += step) {
    const double dy = y - hint.center_px.y();
    const double dy2 = dy * dy;
    const float* row = image.pixels.data() + static_cast<std::size_t>(y) * image.width + xs;
    const auto take = [&](std::vector<float>* out, int ka, int kb) {
      for (int k = ka; k <= kb; ++k) out->push_back(row[k * step]);
    };
    const auto chord = [&](double t, bool strict, int* ka, int* kb) {
      row_chord(hint.center_px.x(), dy2, xs, step, 0, kn, t, strict, ka, kb);
    };
    int ia, ib, oa, ob, la, lb;
    chord(inner_r2, false, &ia, &ib);
    take(&inner, ia, ib);
    chord(ring_hi2, false, &oa, &ob);  // the ring: d2 <= ring_hi2 but not d2 < ring_lo2
    chord(ring_lo2, true, &la, &lb);
    if (la > lb) {
      take(&ring, oa, ob);
    } else {
      take(&ring, oa, std::min(ob, la - 1));
      take(&ring, std::max(oa, lb + 1), ob);
    }
  }
  DotLevels levels;
  levels.dot = median(&inner);
  levels.background = median(&ring);
  if (hint.polarity == Polarity::automatic)
    levels.polarity = levels.dot < levels.background ? Polarity::dark : Polarity::light;
  else
    levels.polarity = hint.polarity;
  return levels;
}

std::vector<EdgePixel> sobel_edge_pixels(const GrayImage& image, const DotHint& hint, const Window& window,
                                         Polarity polarity) {
  // The 3x3 Sobel operator on the bounding box of the annulus [0.5, 1.6] x radius (+1 px)
  // around the hint (the dot's rim), in plain loops the compiler vectorises.
  const double r_in = 0.5 * hint.radius_px, r_out = 1.6 * hint.radius_px + 1.0;
  const double r_in2 = r_in * r_in, r_out2 = r_out * r_out;
  const int reach = static_cast<int>(std::ceil(r_out)) + 1;  // + 1: neighbours for NMS
  const int cx = static_cast<int>(std::lround(hint.center_px.x()));
  const int cy = static_cast<int>(std::lround(hint.center_px.y()));
  const int x0 = std::max(window.x0 + 1, cx - reach), x1 = std::min(window.x1 - 1, cx + reach);
  const int y0 = std::max(window.y0 + 1, cy - reach), y1 = std::min(window.y1 - 1, cy + reach);
  std::vector<EdgePixel> edges;
  if (x1 - x0 < 4 || y1 - y0 < 4) return edges;
  const int w = x1 - x0 + 1, h = y1 - y0 + 1;
  edges.reserve(static_cast<std::size_t>(8.0 * hint.radius_px) + 16);  // ~2 pi r rim pixels, NMS ties
  // Per-thread scratch: no allocation or zeroing per dot. Only the pixels within the outer
  // circle (plus one for the neighbours NMS reads) are computed and read.
  thread_local std::vector<float> gx, gy, mag2;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  if (gx.size() < n) gx.resize(n), gy.resize(n), mag2.resize(n);
  const double band2 = (r_out + 1.5) * (r_out + 1.5);
  for (int j = 0; j < h; ++j) {
    const double dy = y0 + j - hint.center_px.y();
    const double half = band2 - dy * dy;
    if (half < 0.0) continue;
    const double sq = std::sqrt(half);
    const int ia = std::max(0, static_cast<int>(std::floor(hint.center_px.x() - sq)) - x0);
    const int ib = std::min(w - 1, static_cast<int>(std::ceil(hint.center_px.x() + sq)) - x0);
    const float* up = &image.pixels[static_cast<std::size_t>(y0 + j - 1) * image.width + x0];
    const std::size_t row = static_cast<std::size_t>(j) * w;
    sobel_row(up, up + image.width, up + 2 * image.width, &gx[row], &gy[row], &mag2[row], ia, ib);
  }
  // The annulus's pixels in row j: [o0, o1] minus the inner disc's chord [n0, n1] (n0 > n1:
  // none), by the exact tests r_in2 <= d2 <= r_out2 of the pixels' computed d2 (row_chord);
  // found once per row (o0 > o1: the row has none) for both passes below.
  struct Annulus {
    int o0 = 0, o1 = -1, n0 = 0, n1 = -1;
  };
  thread_local std::vector<Annulus> annulus;
  annulus.assign(static_cast<std::size_t>(h), Annulus{});
  // The strongest magnitude in the annulus, then the pixels above a quarter of it.
  float max_mag2 = 0.0f;
  for (int j = 1; j < h - 1; ++j) {
    Annulus& an = annulus[static_cast<std::size_t>(j)];
    const double dy = y0 + j - hint.center_px.y();
    row_chord(hint.center_px.x(), dy * dy, x0, 1, 1, w - 2, r_out2, false, &an.o0, &an.o1);
    if (an.o0 > an.o1) continue;
    row_chord(hint.center_px.x(), dy * dy, x0, 1, an.o0, an.o1, r_in2, true, &an.n0, &an.n1);
    if (an.n0 > an.n1) an.n0 = an.o1 + 1, an.n1 = an.o1;
    const float* m0 = &mag2[static_cast<std::size_t>(j) * w];
    max_mag2 = util::max_of(m0, an.o0, std::min(an.n0, an.o1 + 1), max_mag2);
    max_mag2 = util::max_of(m0, std::max(an.n1 + 1, an.o0), an.o1 + 1, max_mag2);
  }
  const float threshold2 = 0.0625f * max_mag2;  // magnitude above a quarter of the strongest
  constexpr float kTan22_5 = 0.41421356f;
  const double outward = polarity == Polarity::light ? -1.0 : 1.0;
  for (int j = 1; j < h - 1; ++j) {
    const auto [o0, o1, n0, n1] = annulus[static_cast<std::size_t>(j)];
    if (o0 > o1) continue;
    const double dy = y0 + j - hint.center_px.y();
    const std::size_t row = static_cast<std::size_t>(j) * w;
    const float* m0 = &mag2[row];
    const float* mu = m0 - w;
    const float* md = m0 + w;
    const auto edge_pixel = [&](int i) {  // i: a pixel not below the threshold (scan below)
      const float m = m0[i];
      const double dx = x0 + i - hint.center_px.x();
      const double d2 = dx * dx + dy * dy;
      const float sx = gx[row + i], sy = gy[row + i];
      // Gradient towards the bright side (outward for a dark dot, inward for a light one),
      // within 60 degrees of the radial direction: cos > 0.5.
      const double radial = (sx * dx + sy * dy) * outward;
      if (!(radial > 0.0 && radial * radial > 0.25 * static_cast<double>(m) * d2)) return;
      // Non-maximum suppression along the gradient, direction quantised to 4 axes; ties are
      // kept on both sides so that the choice has no bias.
      const float ax = std::abs(sx), ay = std::abs(sy);
      float a, b;
      if (ay <= kTan22_5 * ax) {
        a = m0[i - 1], b = m0[i + 1];
      } else if (ax <= kTan22_5 * ay) {
        a = mu[i], b = md[i];
      } else if ((sx > 0) == (sy > 0)) {
        a = mu[i - 1], b = md[i + 1];
      } else {
        a = mu[i + 1], b = md[i - 1];
      }
      if (m >= a && m >= b && m > 0.0f) edges.push_back({x0 + i, y0 + j, sx, sy});
    };
    // The pixels at or above the threshold, found four at a time.
    const auto scan = [&](int a, int b) {
      for (int i = util::first_not_below(m0, a, b, threshold2); i < b; i = util::first_not_below(m0, i + 1, b, threshold2))
        edge_pixel(i);
    };
    scan(o0, std::min(n0, o1 + 1));
    scan(std::max(n1 + 1, o0), o1 + 1);
  }
  return edges;
}

}  // namespace circlecal::locate_detail

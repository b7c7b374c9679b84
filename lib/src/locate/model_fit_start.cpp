// model_fit's start (see model_fit.cpp for the method).
#include "locate/model_fit_start.hpp"

#include "util/byte_scan.hpp"
#include "util/float_bounds.hpp"

#include <algorithm>
#include <cstdint>

namespace circlecal::model_fit_detail {

// ---------------------------------------------------------------------------------------
// Start: threshold, connected component, moments, edge width.

// Otsu's threshold of the square's pixels (256 bins between lo and hi).
double otsu_threshold(const GrayImage& image, const Window& s, double lo, double hi) {
  constexpr int kBins = 256;
  std::array<std::uint32_t, kBins> hist{};  // counts (exact in the doubles below)
  const double scale = kBins / (hi - lo);
  // A grid of at most ~4096 samples: the histogram's shape needs no more.
  const int stride = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(s.size()) / 4096.0)));
  for (int y = s.y0; y <= s.y1; y += stride) {
    const float* row = image.pixels.data() + static_cast<std::size_t>(y) * image.width;
    for (int x = s.x0; x <= s.x1; x += stride) {
      const int b = std::clamp(static_cast<int>((row[x] - lo) * scale), 0, kBins - 1);
      ++hist[b];
    }
  }
  double total = 0.0, sum = 0.0;
  for (int b = 0; b < kBins; ++b) {
    total += hist[b];
    sum += b * static_cast<double>(hist[b]);
  }
  double w0 = 0.0, s0 = 0.0, best = -1.0;
  int best_bin = kBins / 2;
  for (int b = 0; b + 1 < kBins; ++b) {
    w0 += hist[b];
    s0 += b * static_cast<double>(hist[b]);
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


Labels label_component(const GrayImage& image, const Window& s, double threshold, bool dark, int seed_x, int seed_y) {
  Labels L;
  const int side = s.side();
  const int height = s.y1 - s.y0 + 1;
  L.label.resize(s.size());
  // Compared with the float that splits the floats as the threshold does (a comparison of
  // floats vectorises; one of a float with a double does not).
  const float t = dark ? util::least_float_not_below(threshold) : util::largest_float_not_above(threshold);
  for (int y = s.y0; y <= s.y1; ++y) {
    const float* row = image.pixels.data() + static_cast<std::size_t>(y) * image.width + s.x0;
    std::uint8_t* lab = L.label.data() + static_cast<std::size_t>(y - s.y0) * side;
    if (dark) {
      for (int q = 0; q < side; ++q) lab[q] = row[q] < t ? 2 : 0;
    } else {
      for (int q = 0; q < side; ++q) lab[q] = row[q] > t ? 2 : 0;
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
    const int a = util::find_backward<false>(lab, 0, px, 2) + 1;
    const int b = util::find_forward<false>(lab, px + 1, side, 2) - 1;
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
      // The first pixel of each run of 2s that meets [a, b] (at a, or where a run starts).
      const std::uint8_t* nl = L.label.data() + static_cast<std::size_t>(ny) * side;
      for (int q = util::find_forward<true>(nl, a, b + 1, 2); q <= b;
           q = util::find_forward<true>(nl, util::find_forward<false>(nl, q + 1, b + 1, 2), b + 1, 2)) {
        stack.push_back({q, ny});
      }
    }
  }
  return L;
}

void dilate_runs(const RowRuns& in, int side, int height, int r, std::vector<std::uint64_t>* scratch, RowRuns* out) {
  r = std::max(0, std::min(r, std::max(side, height)));  // a larger r dilates no further (and cannot overflow)
  RowRuns widened;
  widened.reset(height);
  for (int y = 0; y < height; ++y) {
    for (int k = in.off[y]; k < in.off[y + 1]; ++k) widened.add(in.runs[k].a - r, in.runs[k].b + r, 0, side);
    widened.end_row();
  }
  window_union(widened, r, 0, height, side, scratch, out);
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
// objects) in the search window's labels; f(x, y) for each, in row order. Each pixel is
// tested, but only those of a row's chord of the outer ellipse minus that of the inner
// one (each rounded by a pixel towards the tested side) are visited.
template <typename F>
void for_near(const Window& sub, const Window& search, const Labels& labels, const EllipseGuess& ref, double lo,
              double hi, const F& f) {
  const Eigen::Matrix2d M = ref.inverse();
  const Eigen::Vector2d m = M.col(0);
  const double lo2 = lo > 0.0 ? lo * lo : -1.0, hi2 = hi * hi;
  const int side = search.side();
  for (int y = sub.y0; y <= sub.y1; ++y) {
    const std::uint8_t* lab = labels.label.data() + static_cast<std::size_t>(y - search.y0) * side - search.x0;
    const Eigen::Vector2d q0 = M * (Eigen::Vector2d(sub.x0, y) - ref.c);
    double qa, qb;
    if (!chord_roots(q0, m, hi, &qa, &qb)) continue;
    const int xa = clamped_floor(sub.x0 + qa - 1.0, sub.x0, sub.x1 + 1);
    const int xb = clamped_ceil(sub.x0 + qb + 1.0, sub.x0 - 1, sub.x1);
    // Pixels in [skip_a, skip_b) are inside the inner ellipse.
    int skip_a = xb + 1, skip_b = xb + 1;
    if (lo > 0.0 && chord_roots(q0, m, lo, &qa, &qb)) {
      skip_a = clamped_ceil(sub.x0 + qa + 1.0, xa, xb + 1);
      skip_b = std::max(skip_a, clamped_floor(sub.x0 + qb - 1.0, xa, xb + 1));
    }
    const auto visit = [&](int x_begin, int x_end) {
      for (int x = x_begin; x < x_end; ++x) {
        const Eigen::Vector2d q = q0 + static_cast<double>(x - sub.x0) * m;
        const double d2 = q.squaredNorm();
        if (d2 > hi2 || d2 < lo2 || lab[x] == 2) continue;
        f(x, y);
      }
    };
    visit(xa, std::min(skip_a, xb + 1));
    visit(std::max(skip_b, xa), xb + 1);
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
  // Per row, Σ w, Σ w dx and Σ w dx²; dy is the row's.
  double rw = 0.0, rwx = 0.0, rwxx = 0.0;
  int row_y = sub.y0;
  const auto end_row = [&] {
    const double dy = row_y - oy;
    m0 += rw;
    mx += rwx;
    my += rw * dy;
    mxx += rwxx;
    mxy += rwx * dy;
    myy += rw * dy * dy;
    rw = rwx = rwxx = 0.0;
  };
  for_near(sub, search, labels, ref, 0.0, 1.0 + pad / ref.b, [&](int x, int y) {
    if (y != row_y) {
      end_row();
      row_y = y;
    }
    const double w = (image.at(x, y) - h) * inv_k;
    const double dx = x - ox;
    rw += w;
    rwx += w * dx;
    rwxx += w * dx * dx;
  });
  end_row();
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


}  // namespace circlecal::model_fit_detail

// model_fit's clutter mask (see model_fit.cpp for the method).
#include "locate/model_fit_mask.hpp"

#include "locate/model_fit_start.hpp"
#include "util/row_extrema.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

namespace circlecal::model_fit_detail {

void build_mask(const GrayImage& image, const Window& w, const Params& x, std::vector<std::uint8_t>* mask) {
  const int side = w.side();
  const int height = w.y1 - w.y0 + 1;
  const std::size_t n = w.size();
  mask->clear();  // no seed: nothing to leave out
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
  // Along a row |M (p - c)|² is a quadratic in x: the row's chord inside radius u, as roots.
  const Eigen::Vector2d m1 = M.col(0);
  const double a2 = m1.squaredNorm();
  const auto roots = [&](int y, double u, double* qa, double* qb) {
    return chord_roots(M * (Eigen::Vector2d(w.x0, y) - c), m1, u, qa, qb);
  };
  // Per row, [skip_a, skip_b): within far_u (conservatively), skipped as a whole. A pixel
  // two or more columns outside the chord's roots is beyond far_u without testing it (|M p|²
  // is convex along the row: a2 d² above far_u² at d columns from a root).
  std::vector<int> skip_a(static_cast<std::size_t>(height), side), skip_b(static_cast<std::size_t>(height), side);
  std::vector<double> far_a(static_cast<std::size_t>(height)), far_b(static_cast<std::size_t>(height));
  for (int r = 0; r < height; ++r) {
    double qa, qb;
    const std::size_t ri = static_cast<std::size_t>(r);
    far_a[ri] = -std::numeric_limits<double>::infinity();  // no chord: every pixel tested
    far_b[ri] = std::numeric_limits<double>::infinity();
    if (!roots(w.y0 + r, far_u, &qa, &qb)) continue;
    skip_a[ri] = clamped_ceil(qa + 1e-9, 0, side);
    skip_b[ri] = clamped_floor(qb - 1e-9, -1, side - 1) + 1;
    far_a[ri] = qa;
    far_b[ri] = qb;
  }
  // v, the pixel's grey from the background towards the dot grey, three rows at a time
  // (rows r - 1, r, r + 1 at r % 3), where the seed test reads it: off the skipped chords of
  // rows r - 1..r + 1, plus one column (a loop that vectorises).
  std::vector<double> vrows(3 * static_cast<std::size_t>(side));
  const auto fill_v = [&](int r) {
    const int y = w.y0 + r;
    const float* in = image.pixels.data() + static_cast<std::size_t>(y) * image.width + w.x0;
    double* out = vrows.data() + static_cast<std::size_t>(r % 3) * side;
    int ka = 0, kb = side;  // the columns not needed
    for (int rr = std::max(0, r - 1); rr <= std::min(height - 1, r + 1); ++rr) {
      const std::size_t ri = static_cast<std::size_t>(rr);
      ka = std::max(ka, skip_a[ri]);
      kb = std::min(kb, skip_b[ri]);
    }
    ka = std::min(side, ka + 1);
    kb = std::max(ka, kb - 1);
    const auto fill = [&](int qa, int qb) {
      for (int q = qa; q < qb; ++q) {
        const int px = w.x0 + q;
        out[q] = (in[q] - light.background(px, y)) / light.contrast(px, y);
      }
    };
    fill(0, ka);
    fill(kb, side);
  };
  const auto v_row = [&](int r) { return vrows.data() + static_cast<std::size_t>(r % 3) * side; };
  // The seed test's columns of row r: off the skipped chord, with a full neighbourhood.
  const auto seed_ranges = [&](int r) {
    const std::size_t ri = static_cast<std::size_t>(r);
    const int sa = skip_a[ri], sb = skip_b[ri] > sa ? skip_b[ri] : sa;
    return std::array<std::pair<int, int>, 2>{std::pair<int, int>{1, std::min(sa, side - 1)},
                                              std::pair<int, int>{std::max(1, sb), side - 1}};
  };
  // may_seed[r]: row r may hold a seed. A seed needs v > 0.5 at its own pixel, so a row whose
  // greys are bounded away from that (their extreme towards the dot against the light's
  // range over the row, both affine in x) has none; its v, and that of rows next only to
  // such rows, is never needed. The margin covers the rounding of v's own computation.
  std::vector<char> may_seed(static_cast<std::size_t>(height), 0);
  for (int r = 1; r + 1 < height; ++r) {
    const int y = w.y0 + r;
    const auto ranges = seed_ranges(r);
    int qmin = side, qmax = -1;
    for (const auto& [qa, qb] : ranges)
      if (qa < qb) qmin = std::min(qmin, qa), qmax = std::max(qmax, qb - 1);
    if (qmax < qmin) continue;
    const double b0 = light.background(w.x0 + qmin, y), b1 = light.background(w.x0 + qmax, y);
    const double c0 = light.contrast(w.x0 + qmin, y), c1 = light.contrast(w.x0 + qmax, y);
    const double c_least = std::min(std::abs(c0), std::abs(c1));
    if (!((c0 > 0.0 && c1 > 0.0) || (c0 < 0.0 && c1 < 0.0)) || !(c_least > 0.0)) {
      may_seed[static_cast<std::size_t>(r)] = 1;  // the contrast changes sign: test every pixel
      continue;
    }
    // The largest (grey - background) towards the dot's side over the row: the largest grey
    // for a light dot (contrast > 0), the least for a dark one.
    const float* in = image.pixels.data() + static_cast<std::size_t>(y) * image.width + w.x0;
    const bool light_dot = c0 > 0.0;
    float extreme = light_dot ? -std::numeric_limits<float>::infinity() : std::numeric_limits<float>::infinity();
    for (const auto& [qa, qb] : ranges)
      if (qa < qb) extreme = light_dot ? util::max_of(in, qa, qb, extreme) : util::min_of(in, qa, qb, extreme);
    const double towards = light_dot ? extreme - std::min(b0, b1) : std::max(b0, b1) - extreme;
    const double scale = std::max({std::abs(double{extreme}), std::abs(b0), std::abs(b1)});
    may_seed[static_cast<std::size_t>(r)] = towards / c_least > 0.5 - 1e-9 * (1.0 + scale / c_least);
  }
  const auto v_needed = [&](int r) {
    for (int rr = std::max(1, r - 1); rr <= std::min(height - 2, r + 1); ++rr)
      if (may_seed[static_cast<std::size_t>(rr)]) return true;
    return false;
  };
  if (height > 0 && v_needed(0)) fill_v(0);
  // Seeds: dot-like pixels of the far zone whose 3x3 neighbourhood is too (its sum of v
  // above 4.5, summed row by row in a loop that vectorises), off the skipped chord; as runs
  // per row.
  RowRuns seeds;
  seeds.reset(height);
  std::vector<double> sum3(static_cast<std::size_t>(side));
  const auto seed_row = [&](int r) {
    const int y = w.y0 + r;
    if (r + 1 < height && v_needed(r + 1)) fill_v(r + 1);
    if (r == 0 || r + 1 == height) return;  // no full neighbourhood
    const std::size_t ri = static_cast<std::size_t>(r);
    if (!may_seed[ri]) return;
    const double* v0 = v_row(r);
    const double *va = v_row(r - 1), *vc = v_row(r + 1);
    const double ta = far_a[ri] - 2.0, tb = far_b[ri] + 2.0;  // tested within (ta, tb)
    for (const auto& [qa, qb] : seed_ranges(r)) {
      for (int q = qa; q < qb; ++q) {
        sum3[q] = va[q - 1] + va[q] + va[q + 1] + v0[q - 1] + v0[q] + v0[q + 1] + vc[q - 1] + vc[q] + vc[q + 1];
      }
      for (int q = qa; q < qb; ++q) {
        if (!(v0[q] > 0.5) || !(sum3[q] > 4.5)) continue;
        if (q > ta && q < tb && !(unit_d2(w.x0 + q, y) > far_u * far_u)) continue;
        seeds.add_cell(q);
      }
    }
  };
  for (int r = 0; r < height; ++r) {
    seed_row(r);
    seeds.end_row();
  }
  if (seeds.runs.empty()) return;
  RowRuns grown;
  std::vector<std::uint64_t> scratch;
  dilate_runs(seeds, side, height, 2 + static_cast<int>(std::ceil(2.0 * sigma)), &scratch, &grown);
  mask->assign(n, 0);
  // The mask: the grown seeds beyond near_u. Per row, two or more columns outside the near_u
  // chord's roots a grown pixel is beyond it, two or more inside it is within; the columns
  // between are tested. A row the chord misses by more than rounding is beyond it throughout.
  for (int r = 0; r < height; ++r) {
    std::uint8_t* out = mask->data() + static_cast<std::size_t>(r) * side;
    const int y = w.y0 + r;
    // The grown runs' columns within [xa, xb): all set (beyond), or each tested.
    const auto apply = [&](int xa, int xb, bool test) {
      for (int k = grown.off[r]; k < grown.off[r + 1]; ++k) {
        const int a = std::max({xa, grown.runs[k].a, 0}), b = std::min({xb, grown.runs[k].b, side});
        for (int q = a; q < b; ++q) {
          if (!test || unit_d2(w.x0 + q, y) > near_u * near_u) out[q] = 1;
        }
      }
    };
    double qa, qb;
    if (!roots(y, near_u, &qa, &qb)) {
      const Eigen::Vector2d q0 = M * (Eigen::Vector2d(w.x0, y) - c);
      const double b1 = q0.dot(m1);
      const double above = q0.squaredNorm() - b1 * b1 / a2 - near_u * near_u;  // the row's least |M p|² over near_u²
      apply(0, side, !(above > 1e-9 * near_u * near_u));
      continue;
    }
    const int na = clamped_floor(qa - 2.0, 0, side), nb = clamped_ceil(qb + 2.0, na, side);
    int ia = nb, ib = nb;  // within near_u: [ia, ib), when the chord is long enough
    if (qb - qa > 8.0) {
      ia = clamped_ceil(qa + 2.0, na, nb);
      ib = clamped_floor(qb - 2.0, ia, nb);
    }
    apply(0, na, false);
    apply(na, ia, true);
    apply(ib, nb, true);
    apply(nb, side, false);
  }
}


}  // namespace circlecal::model_fit_detail

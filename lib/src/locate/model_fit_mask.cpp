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
  const int grow = 2 + static_cast<int>(std::ceil(2.0 * sigma));  // the seeds' dilation (square)
  const auto unit_d2 = [&](int px, int y) { return (M * (Eigen::Vector2d(px, y) - c)).squaredNorm(); };
  // The seeds are looked for in the frame E: the window grown by the dilation and the seed
  // test's one pixel (within the image), so that a neighbour whose body lies beyond the
  // window's edge still masks the part of it inside (before, a seed needed its 3x3
  // neighbourhood within the window, and a neighbour cut by the window's edge stayed in the
  // fit as a dark sliver at the disc's rim). Only the pixels that can reach the fit disc
  // once dilated are tested: within R + grow sqrt 2 + 1 of its centre, per row a chord.
  const int ex0 = std::max(0, w.x0 - grow - 1), ey0 = std::max(0, w.y0 - grow - 1);
  const int ex1 = std::min(image.width - 1, w.x1 + grow + 1), ey1 = std::min(image.height - 1, w.y1 + grow + 1);
  const int eside = ex1 - ex0 + 1, eheight = ey1 - ey0 + 1;
  const int dx = w.x0 - ex0, dy = w.y0 - ey0;  // the window's origin in E
  if (eside < 3 || eheight < 3 || side <= 0 || height <= 0) return;  // no pixel with a full neighbourhood
  const double reach = w.radius + grow * std::sqrt(2.0) + 1.0;
  // Along a row |M (p - c)|² is a quadratic in x: the row's chord inside radius u, as roots
  // (in columns of a frame whose column 0 is at x_origin).
  const Eigen::Vector2d m1 = M.col(0);
  const double a2 = m1.squaredNorm();
  const auto roots = [&](int x_origin, int y, double u, double* qa, double* qb) {
    return chord_roots(M * (Eigen::Vector2d(x_origin, y) - c), m1, u, qa, qb);
  };
  // Per E row: [lo, hi), the columns that may hold a seed (a full neighbourhood in E, within
  // reach of the disc), and [skip_a, skip_b), within far_u (conservatively), skipped as a
  // whole. A pixel two or more columns outside the chord's roots is beyond far_u without
  // testing it (|M p|² is convex along the row: a2 d² above far_u² at d columns from a root).
  const std::size_t eh = static_cast<std::size_t>(eheight);
  std::vector<int> lo(eh, 0), hi(eh, 0), skip_a(eh, eside), skip_b(eh, eside);
  std::vector<double> far_a(eh), far_b(eh);
  Window reachable = w;  // the disc of radius `reach`, within E's columns that have both neighbours
  reachable.x0 = ex0 + 1;
  reachable.x1 = ex1 - 1;
  reachable.radius = reach;
  for (int r = 1; r + 1 < eheight; ++r) {
    const std::size_t ri = static_cast<std::size_t>(r);
    int xa, xb;
    if (!disc_chord(reachable, ey0 + r, &xa, &xb)) continue;
    lo[ri] = xa - ex0;
    hi[ri] = std::max(lo[ri], xb - ex0 + 1);
    double qa, qb;
    far_a[ri] = -std::numeric_limits<double>::infinity();  // no chord: every pixel tested
    far_b[ri] = std::numeric_limits<double>::infinity();
    if (!roots(ex0, ey0 + r, far_u, &qa, &qb)) continue;
    skip_a[ri] = clamped_ceil(qa + 1e-9, 0, eside);
    skip_b[ri] = clamped_floor(qb - 1e-9, -1, eside - 1) + 1;
    far_a[ri] = qa;
    far_b[ri] = qb;
  }
  // The seed test's columns of E row r: [lo, hi) off the skipped chord.
  const auto seed_ranges = [&](int r) {
    const std::size_t ri = static_cast<std::size_t>(r);
    const int sa = skip_a[ri], sb = skip_b[ri] > sa ? skip_b[ri] : sa;
    return std::array<std::pair<int, int>, 2>{std::pair<int, int>{lo[ri], std::min(sa, hi[ri])},
                                              std::pair<int, int>{std::max(lo[ri], sb), hi[ri]}};
  };
  // v, the pixel's grey from the background towards the dot grey, three rows at a time
  // (rows r - 1, r, r + 1 at r % 3), where the seed test reads it: the seed columns of rows
  // r - 1..r + 1 and one beyond, off their common skipped chord (a loop that vectorises).
  std::vector<double> vrows(3 * static_cast<std::size_t>(eside));
  const auto fill_v = [&](int r) {
    const int y = ey0 + r;
    const float* in = image.pixels.data() + static_cast<std::size_t>(y) * image.width + ex0;
    double* out = vrows.data() + static_cast<std::size_t>(r % 3) * eside;
    int va = eside, vb = 0;   // the columns needed
    int ka = 0, kb = eside;   // the columns not needed
    for (int rr = std::max(1, r - 1); rr <= std::min(eheight - 2, r + 1); ++rr) {
      const std::size_t ri = static_cast<std::size_t>(rr);
      if (lo[ri] >= hi[ri]) continue;  // a row out of reach reads no v
      va = std::min(va, lo[ri] - 1);
      vb = std::max(vb, hi[ri] + 1);
      ka = std::max(ka, skip_a[ri]);
      kb = std::min(kb, skip_b[ri]);
    }
    ka = std::min(eside, ka + 1);
    kb = std::max(ka, kb - 1);
    const auto fill = [&](int qa, int qb) {
      for (int q = qa; q < qb; ++q) {
        const int px = ex0 + q;
        out[q] = (in[q] - light.background(px, y)) / light.contrast(px, y);
      }
    };
    va = std::max(va, 0);
    vb = std::min(vb, eside);
    fill(va, std::min(ka, vb));
    fill(std::max(kb, va), vb);
  };
  const auto v_row = [&](int r) { return vrows.data() + static_cast<std::size_t>(r % 3) * eside; };
  // may_seed[r]: row r may hold a seed. A seed needs v > 0.5 at its own pixel, so a row whose
  // greys are bounded away from that (their extreme towards the dot against the light's
  // range over the row, both affine in x) has none; its v, and that of rows next only to
  // such rows, is never needed. The margin covers the rounding of v's own computation.
  std::vector<char> may_seed(eh, 0);
  for (int r = 1; r + 1 < eheight; ++r) {
    const int y = ey0 + r;
    const auto ranges = seed_ranges(r);
    int qmin = eside, qmax = -1;
    for (const auto& [qa, qb] : ranges)
      if (qa < qb) qmin = std::min(qmin, qa), qmax = std::max(qmax, qb - 1);
    if (qmax < qmin) continue;
    const double b0 = light.background(ex0 + qmin, y), b1 = light.background(ex0 + qmax, y);
    const double c0 = light.contrast(ex0 + qmin, y), c1 = light.contrast(ex0 + qmax, y);
    const double c_least = std::min(std::abs(c0), std::abs(c1));
    if (!((c0 > 0.0 && c1 > 0.0) || (c0 < 0.0 && c1 < 0.0)) || !(c_least > 0.0)) {
      may_seed[static_cast<std::size_t>(r)] = 1;  // the contrast changes sign: test every pixel
      continue;
    }
    // The largest (grey - background) towards the dot's side over the row: the largest grey
    // for a light dot (contrast > 0), the least for a dark one.
    const float* in = image.pixels.data() + static_cast<std::size_t>(y) * image.width + ex0;
    const bool light_dot = c0 > 0.0;
    float extreme = light_dot ? -std::numeric_limits<float>::infinity() : std::numeric_limits<float>::infinity();
    for (const auto& [qa, qb] : ranges)
      if (qa < qb) extreme = light_dot ? util::max_of(in, qa, qb, extreme) : util::min_of(in, qa, qb, extreme);
    const double towards = light_dot ? extreme - std::min(b0, b1) : std::max(b0, b1) - extreme;
    const double scale = std::max({std::abs(double{extreme}), std::abs(b0), std::abs(b1)});
    may_seed[static_cast<std::size_t>(r)] = towards / c_least > 0.5 - 1e-9 * (1.0 + scale / c_least);
  }
  const auto v_needed = [&](int r) {
    for (int rr = std::max(1, r - 1); rr <= std::min(eheight - 2, r + 1); ++rr)
      if (may_seed[static_cast<std::size_t>(rr)]) return true;
    return false;
  };
  if (eheight > 0 && v_needed(0)) fill_v(0);
  // Seeds: dot-like pixels of the far zone whose 3x3 neighbourhood is too (its sum of v
  // above 4.5, summed row by row in a loop that vectorises), off the skipped chord; as runs
  // per E row.
  RowRuns seeds;
  seeds.reset(eheight);
  std::vector<double> sum3(static_cast<std::size_t>(eside));
  const auto seed_row = [&](int r) {
    const int y = ey0 + r;
    if (r + 1 < eheight && v_needed(r + 1)) fill_v(r + 1);
    if (r == 0 || r + 1 == eheight) return;  // no full neighbourhood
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
        if (q > ta && q < tb && !(unit_d2(ex0 + q, y) > far_u * far_u)) continue;
        seeds.add_cell(q);
      }
    }
  };
  for (int r = 0; r < eheight; ++r) {
    seed_row(r);
    seeds.end_row();
  }
  if (seeds.runs.empty()) return;
  RowRuns grown;
  std::vector<std::uint64_t> scratch;
  dilate_runs(seeds, eside, eheight, grow, &scratch, &grown);
  mask->assign(n, 0);
  // The mask: the grown seeds beyond near_u, in the window. Per row, two or more columns
  // outside the near_u chord's roots a grown pixel is beyond it, two or more inside it is
  // within; the columns between are tested. A row the chord misses by more than rounding is
  // beyond it throughout.
  for (int r = 0; r < height; ++r) {
    std::uint8_t* out = mask->data() + static_cast<std::size_t>(r) * side;
    const int y = w.y0 + r;
    const int er = r + dy;
    // The grown runs' columns within [xa, xb) (window columns): all set (beyond), or each tested.
    const auto apply = [&](int xa, int xb, bool test) {
      for (int k = grown.off[er]; k < grown.off[er + 1]; ++k) {
        const int a = std::max({xa, grown.runs[k].a - dx, 0}), b = std::min({xb, grown.runs[k].b - dx, side});
        for (int q = a; q < b; ++q) {
          if (!test || unit_d2(w.x0 + q, y) > near_u * near_u) out[q] = 1;
        }
      }
    };
    double qa, qb;
    if (!roots(w.x0, y, near_u, &qa, &qb)) {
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

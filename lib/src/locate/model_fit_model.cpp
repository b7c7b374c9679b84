// model_fit's model: exact coverage, blur, light, cost, exact gradient and J^T J over the fit
// pixels (the method comment is in model_fit.cpp).
#include "locate/model_fit_model.hpp"

#include "geometry/coverage.hpp"

#if defined(__SSE__)
#include <xmmintrin.h>
#endif

namespace circlecal::model_fit_detail {

namespace {

// J^T J of the model's float Jacobian rows: each Σ a_i b_i in float blocks of 256, each
// block in eight lanes (lane l sums the elements i ≡ l mod 8 in order, the block's tail
// goes to lane 0, the lanes are added in order), the blocks summed in double: H is only
// needed to ~1e-5. With SSE the eight lanes are two registers, with the same arithmetic,
// element for element (no fused multiply-add), as the scalar loop's, which GCC does not
// vectorise; a row a is paired with G rows b at once, so that a's elements are loaded once
// for the G sums (the sums are the same to the bit as one pair at a time).
template <int G>
void dot_group(const float* a, const float* const* b, std::size_t i0, std::size_t i1, double* sums) {
  constexpr std::size_t kLanes = 8;
  float lane[G][kLanes] = {};
  std::size_t i = i0;
#if defined(__SSE__)
  __m128 lo[G], hi[G];
  for (int g = 0; g < G; ++g) lo[g] = hi[g] = _mm_setzero_ps();
  for (; i + kLanes <= i1; i += kLanes) {
    const __m128 alo = _mm_loadu_ps(a + i), ahi = _mm_loadu_ps(a + i + 4);
    for (int g = 0; g < G; ++g) {
      lo[g] = _mm_add_ps(lo[g], _mm_mul_ps(alo, _mm_loadu_ps(b[g] + i)));
      hi[g] = _mm_add_ps(hi[g], _mm_mul_ps(ahi, _mm_loadu_ps(b[g] + i + 4)));
    }
  }
  for (int g = 0; g < G; ++g) {
    _mm_storeu_ps(lane[g], lo[g]);
    _mm_storeu_ps(lane[g] + 4, hi[g]);
  }
#else
  for (; i + kLanes <= i1; i += kLanes) {
    for (int g = 0; g < G; ++g)
      for (std::size_t l = 0; l < kLanes; ++l) lane[g][l] += a[i + l] * b[g][i + l];
  }
#endif
  for (int g = 0; g < G; ++g) {
    for (std::size_t k = i; k < i1; ++k) lane[g][0] += a[k] * b[g][k];
    float block = 0.0f;
    for (std::size_t l = 0; l < kLanes; ++l) block += lane[g][l];
    sums[g] += block;
  }
}

ParamMatrix gram_in_blocks(const std::array<std::vector<float>, kNumParams>& J, std::size_t n) {
  constexpr std::size_t kBlock = 256;
  constexpr int G = 4;
  std::array<std::array<double, kNumParams>, kNumParams> sum{};  // sum[a][b], b >= a
  const float* rows[kNumParams];
  for (int b = 0; b < kNumParams; ++b) rows[b] = J[b].data();
  for (std::size_t i0 = 0; i0 < n; i0 += kBlock) {
    const std::size_t i1 = std::min(n, i0 + kBlock);
    for (int a = 0; a < kNumParams; ++a) {
      int b = a;
      for (; b + G <= kNumParams; b += G) dot_group<G>(rows[a], rows + b, i0, i1, &sum[a][b]);
      for (; b < kNumParams; ++b) dot_group<1>(rows[a], rows + b, i0, i1, &sum[a][b]);
    }
  }
  ParamMatrix H;
  for (int a = 0; a < kNumParams; ++a)
    for (int b = a; b < kNumParams; ++b) H(a, b) = H(b, a) = sum[a][b];
  return H;
}

// The separable blur's one-dimensional passes, with the even kernel's taps ±m folded: for
// j in [0, n), out[j] = w[0] s[j] + Σ_{m=1..R} w[m] (s[j - m·stride] + s[j + m·stride]),
// each sum in that order (w points at the centre tap). Blocks of L elements keep their
// sums in registers over the taps (fewer loads and stores than a pass per tap over the
// run: 6-13% less time per image on the photograph and the big dots); a run's last
// n mod L elements are blocks of one.
template <int L, typename T>
void folded_block(const T* s, std::ptrdiff_t stride, const T* w, int R, int j, T* out) {
  T acc[L];
  for (int l = 0; l < L; ++l) acc[l] = w[0] * s[j + l];
  for (int m = 1; m <= R; ++m) {
    const T wm = w[m];
    const T* lo = s + j - m * stride;
    const T* hi = s + j + m * stride;
    for (int l = 0; l < L; ++l) acc[l] += wm * (lo[l] + hi[l]);
  }
  for (int l = 0; l < L; ++l) out[j + l] = acc[l];
}

template <int L, typename T>
void folded_pass(const T* s, std::ptrdiff_t stride, const T* w, int R, int n, T* out) {
  int j = 0;
  for (; j + L <= n; j += L) folded_block<L>(s, stride, w, R, j, out);
  for (; j < n; ++j) folded_block<1>(s, stride, w, R, j, out);
}

// The pass of a value and its t-derivative: out0 = K ⊛ s0 and out1 = K' ⊛ s0 (kWithS1
// false: the row pass of C) or out1 = K ⊛ s1 + K' ⊛ s0 (the column pass of T0, T1), with
// w, dw the kernel and its derivative (centre taps), folded and blocked as folded_pass.
template <bool kWithS1, int L>
void folded_dt_block(const double* s0, const double* s1, std::ptrdiff_t stride, const double* w, const double* dw,
                     int R, int j, double* out0, double* out1) {
  double acc0[L], acc1[L];
  for (int l = 0; l < L; ++l) {
    acc0[l] = w[0] * s0[j + l];
    acc1[l] = kWithS1 ? w[0] * s1[j + l] + dw[0] * s0[j + l] : dw[0] * s0[j + l];
  }
  for (int m = 1; m <= R; ++m) {
    const std::ptrdiff_t lo = j - m * stride, hi = j + m * stride;
    for (int l = 0; l < L; ++l) {
      const double a0 = s0[lo + l] + s0[hi + l];
      acc0[l] += w[m] * a0;
      acc1[l] += kWithS1 ? w[m] * (s1[lo + l] + s1[hi + l]) + dw[m] * a0 : dw[m] * a0;
    }
  }
  for (int l = 0; l < L; ++l) {
    out0[j + l] = acc0[l];
    out1[j + l] = acc1[l];
  }
}

template <bool kWithS1>
void folded_pass_dt(const double* s0, const double* s1, std::ptrdiff_t stride, const double* w, const double* dw,
                    int R, int n, double* out0, double* out1) {
  constexpr int L = 4;
  int j = 0;
  for (; j + L <= n; j += L) folded_dt_block<kWithS1, L>(s0, s1, stride, w, dw, R, j, out0, out1);
  for (; j < n; ++j) folded_dt_block<kWithS1, 1>(s0, s1, stride, w, dw, R, j, out0, out1);
}

}  // namespace

void bind_row_sums(const GrayImage& image, const Window& window, RowSums* out) {
  out->win = window;
  const int side = window.side(), rows = window.y1 - window.y0 + 1;
  const std::size_t n = side > 0 && rows > 0 ? static_cast<std::size_t>(side + 1) * rows : 0;
  out->i.resize(n);
  out->iu.resize(n);
  out->ii.resize(n);
  out->inv_s = window.inv_radius();
  const double inv_s = out->inv_s;
  // kRows rows at a time, interleaved: each row's sums are a chain of dependent additions,
  // so one row at a time waits on their latency. The group's sums run over the union of its
  // rows' disc chords, [qa, qb) in window columns: 0 before it, its total after it.
  constexpr int kRows = 4;
  for (int r0 = 0; r0 < rows && side > 0; r0 += kRows) {
    const int nr = std::min(kRows, rows - r0);
    int qa = side, qb = 0;
    for (int r = r0; r < r0 + nr; ++r) {
      int xa, xb;
      if (!disc_chord(window, window.y0 + r, &xa, &xb) || xb < xa) continue;
      qa = std::min(qa, xa - window.x0);
      qb = std::max(qb, xb - window.x0 + 1);
    }
    if (qb <= qa) qa = qb = 0;
    const float* row[kRows];
    double* si_out[kRows];
    double* siu_out[kRows];
    double* sii_out[kRows];
    double si[kRows] = {}, siu[kRows] = {}, sii[kRows] = {};
    for (int l = 0; l < kRows; ++l) {
      const int r = r0 + std::min(l, nr - 1);  // a short group repeats its last row
      row[l] = image.pixels.data() + static_cast<std::size_t>(window.y0 + r) * image.width + window.x0;
      const std::size_t o = static_cast<std::size_t>(r) * (side + 1);
      si_out[l] = out->i.data() + o;
      siu_out[l] = out->iu.data() + o;
      sii_out[l] = out->ii.data() + o;
      std::fill(si_out[l], si_out[l] + qa + 1, 0.0);
      std::fill(siu_out[l], siu_out[l] + qa + 1, 0.0);
      std::fill(sii_out[l], sii_out[l] + qa + 1, 0.0);
    }
    for (int q = qa; q < qb; ++q) {
      const double u = (window.x0 + q - window.cx) * inv_s;
      for (int l = 0; l < kRows; ++l) {
        const double I = row[l][q];
        si[l] += I;
        siu[l] += I * u;
        sii[l] += I * I;
        si_out[l][q + 1] = si[l];
        siu_out[l][q + 1] = siu[l];
        sii_out[l][q + 1] = sii[l];
      }
    }
    for (int l = 0; l < kRows; ++l) {
      std::fill(si_out[l] + qb + 1, si_out[l] + side + 1, si[l]);
      std::fill(siu_out[l] + qb + 1, siu_out[l] + side + 1, siu[l]);
      std::fill(sii_out[l] + qb + 1, sii_out[l] + side + 1, sii[l]);
    }
  }
}

void Model::bind(const GrayImage* image, const Window& window) {
  image_ = image;
  bind_row_sums(*image, window, &sums_);
}

void Model::evaluate(const std::vector<Span>& spans, const Params& x, bool full, Evaluation* ev) {
  const Window& win = sums_.win;
  const Eigen::Matrix2d A = matrix_of(x);
  const Eigen::Matrix2d M = A.inverse();
  const Eigen::Vector2d c(x[kCx], x[kCy]);
  const double h = x[kH];
  const double k = x[kK];
  const Kernel K = make_kernel(x[kT]);
  const int R = K.radius;
  // The Jacobian channels (H only) use the kernel cut at 3σ: it holds 99.7% of the weight.
  const int RH = std::min(R, std::max(1, static_cast<int>(std::ceil(3.0 * sigma_of_t(x[kT])))));
  // The kernel's taps -RH..RH in float (index m + RH), for the Jacobian channels.
  std::array<float, 2 * kMaxRadius + 1> wf{};
  for (int m = -RH; m <= RH; ++m) wf[m + RH] = static_cast<float>(K.w[m + R]);

  // Output region: the window ∩ the ellipse's bounding box dilated by 1 + R (elsewhere in
  // the window B = 0). The grid is the output region dilated by R.
  const double ex = std::hypot(A(0, 0), A(0, 1)), ey = std::hypot(A(1, 0), A(1, 1));
  const int ox0 = clamped_floor(c.x() - ex - 1 - R, win.x0, win.x1 + 1);
  const int ox1 = clamped_ceil(c.x() + ex + 1 + R, win.x0 - 1, win.x1);
  const int oy0 = clamped_floor(c.y() - ey - 1 - R, win.y0, win.y1 + 1);
  const int oy1 = clamped_ceil(c.y() + ey + 1 + R, win.y0 - 1, win.y1);
  const bool any = ox0 <= ox1 && oy0 <= oy1;
  const int gx0 = ox0 - R, gy0 = oy0 - R;
  const int gw = any ? ox1 - ox0 + 1 + 2 * R : 0;
  const int gh = any ? oy1 - oy0 + 1 + 2 * R : 0;
  n_band_ = 0;
  band_row_.assign(1, 0);
  fit_runs_.clear();
  oact_.reset(0);

  if (any) {
    resize(static_cast<std::size_t>(gw) * static_cast<std::size_t>(gh));

    // ---- Exact coverage and its derivatives. A mapped pixel's bounding circle (radius rho
    // in the unit frame) is fully outside if |q| >= 1 + rho, inside if |q| <= 1 - rho; along
    // a row |q|² is a quadratic in x, so each row splits into outside / band / inside runs.
    const Eigen::Vector2d m1 = M.col(0);
    const double rho = coverage::detail::mapped_pixel_radius(M);
    Eigen::Vector2d dc;
    Eigen::Matrix2d dA;
    band_.reset(gh);
    for (int ly = 0; ly < gh; ++ly) {
      const std::size_t row = static_cast<std::size_t>(ly) * gw;
      double* Crow = C_.data() + row;
      std::fill_n(Crow, gw, 0.0);
      const Eigen::Vector2d q0 = M * (Eigen::Vector2d(gx0, gy0 + ly) - c);
      // |q0 + t m1| < radius  <=>  t in (t_lo, t_hi); cells [first, last] (with a 1e-9 margin).
      const auto range = [&](double radius, double grow, int* first, int* last) {
        double t_lo, t_hi;
        if (!chord_roots(q0, m1, radius, &t_lo, &t_hi)) return false;
        *first = clamped_ceil(t_lo - grow, 0, gw);
        *last = clamped_floor(t_hi + grow, -1, gw - 1);
        return *first <= *last;
      };
      int o_first, o_last;
      if (range(1.0 + rho, 1e-9, &o_first, &o_last)) {
        int i_first = o_last + 1, i_last = o_last;  // empty inner run unless found
        if (rho < 1.0 && range(1.0 - rho, -1e-9, &i_first, &i_last)) {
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
          reserve_band(n_band_ + static_cast<std::size_t>(b - a));
          Eigen::Vector2d q = q0 + static_cast<double>(a) * m1;
          for (int lx = a; lx < b; ++lx, q += m1, ++n_band_) {
            Crow[lx] = coverage::detail::ellipse_coverage_unit_frame(q, M, A, &dc, &dA);
            band_cells_[n_band_] = row + lx;
            dC_[0][n_band_] = static_cast<float>(dc.x());
            dC_[1][n_band_] = static_cast<float>(dc.y());
            dC_[2][n_band_] = static_cast<float>(dA(0, 0));
            dC_[3][n_band_] = static_cast<float>(dA(0, 1) + dA(1, 0));
            dC_[4][n_band_] = static_cast<float>(dA(1, 1));
          }
        };
        band_run(o_first, i_first);
        band_run(std::max(i_first, i_last + 1), o_last + 1);
      }
      band_.end_row();
      band_row_.push_back(static_cast<int>(n_band_));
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
        folded_pass_dt<false>(C_.data() + ia, nullptr, 1, K.w.data() + R, K.dw.data() + R, R, len, t0, t1);
      }
      if (full) {
        for (int b = band_row_[ly]; b < band_row_[ly + 1]; ++b) {
          const int lx = static_cast<int>(band_cells_[b] - row);
          const int m0 = std::max(-RH, R - lx), m1e = std::min(RH, gw - R - 1 - lx);
          for (int ch = 0; ch < 5; ++ch) {
            const float d = dC_[ch][b];
            float* t = TJ_[ch].data() + band_cells_[b];
            for (int m = m0; m <= m1e; ++m) t[m] += wf[m + RH] * d;
          }
        }
      }
    }

    // ---- Output runs of rows [R, gh - R): the row-pass cells dilated by R along the column.
    // Elsewhere B = C (0 or 1). The column pass itself runs in the fit loop, on fit cells.
    window_union(tact_, R, R, gh - R, gw, &union_scratch_, &oact_);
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
  const double inv_s = sums_.inv_s;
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
  // A run of n constant pixels from px0 in row y: residual base0 + slope u - I, its sums
  // from the row sums.
  const auto constant = [&](int y, int px0, int n, double v, bool inside) {
    if (n <= 0) return;
    const double hr = h + hy * v, kr = k + ky * v;
    const double base0 = inside ? hr + kr : hr, slope = inside ? hx + kx : hx;
    const RowSums::Run run = sums_.run(y, px0, n);
    const double nn = run.n, su = run.su, suu = run.suu, si = run.si, siu = run.siu, sii = run.sii;
    const double c1 = nn * base0 + slope * su - si;
    const double cu = base0 * su + slope * suu - siu;
    const double c2 = nn * base0 * base0 + 2.0 * base0 * slope * su + slope * slope * suu - 2.0 * (base0 * si + slope * siu) + sii;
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
    const double v = (s.y - win.cy) * inv_s;
    const double hr = h + hy * v, kr = k + ky * v;
    const bool row_in = any && s.y >= oy0 && s.y <= oy1;
    int px = s.x_begin;
    if (row_in) {
      const int oy = s.y - oy0;
      const std::size_t grow = static_cast<std::size_t>(s.y - gy0) * gw;
      const int xa = std::max(s.x_begin, ox0), xb = std::min(s.x_end, ox1 + 1);
      if (xa < xb) {
        constant(s.y, px, xa - px, v, false);  // left of the output region: B = 0
        px = xa;
        for (int kk = oact_.off[oy]; kk < oact_.off[oy + 1] && px < xb; ++kk) {
          const int ra = std::max(oact_.runs[kk].a + gx0, px), rb = std::min(oact_.runs[kk].b + gx0, xb);
          if (ra >= rb) continue;
          if (ra > px) constant(s.y, px, ra - px, v, C_[grow + (px - gx0)] > 0.5);
          const std::size_t i0 = grow + (ra - gx0);
          const int n = rb - ra;
          // Column pass: B and dB/dt of the run.
          double* B = o0_.data();
          double* dBt = o1_.data();
          folded_pass_dt<true>(T0_.data() + i0, T1_.data() + i0, gw, K.w.data() + R, K.dw.data() + R, R, n, B, dBt);
          double* rg = Rg_.data() + i0;
          const float* obs = row + ra;
          double c2 = 0.0, c1 = 0.0, cu = 0.0, ck = 0.0, cku = 0.0, ct = 0.0;
          for (int j = 0; j < n; ++j) {
            const double u = (ra + j - win.cx) * inv_s;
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
            if (kpf_.size() < static_cast<std::size_t>(n)) kpf_.resize(static_cast<std::size_t>(n));
            float* kpf = kpf_.data();
            for (int j = 0; j < n; ++j) {
              const double u = (ra + j - win.cx) * inv_s;
              const double kp = kr + kx * u;
              kpf[j] = static_cast<float>(kp);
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
              folded_pass<8>(TJ_[ch].data() + i0, gw, wf.data() + RH, RH, n, jj);
              for (int j = 0; j < n; ++j) jj[j] *= kpf[j];  // times the local contrast k(p)
            }
          }
          n_model += static_cast<std::size_t>(n);
          px = rb;
        }
        if (px < xb) constant(s.y, px, xb - px, v, C_[grow + (px - gx0)] > 0.5);
        px = xb;
      }
    }
    if (px < s.x_end) constant(s.y, px, s.x_end - px, v, false);  // outside the output region
  }

  // ---- Adjoint for the geometry gradient: U = residuals convolved along the row, on the
  // band dilated by R along the column, then (K ⊛ r)(q) = Σ_n w_n U(q + n rows) at the band
  // cells q whose footprint lies in the grid (the others are > R from every fit pixel).
  Eigen::Matrix<double, 5, 1> g_geo = Eigen::Matrix<double, 5, 1>::Zero();
  if (any && n_band_ > 0 && n_model > 0) {
    RowRuns& inner = inner_;
    inner.reset(gh);
    for (int ly = 0; ly < gh; ++ly) {
      if (ly >= R && ly < gh - R) {
        for (int kk = band_.off[ly]; kk < band_.off[ly + 1]; ++kk) inner.add(band_.runs[kk].a, band_.runs[kk].b, R, gw - R);
      }
      inner.end_row();
    }
    window_union(inner, R, 0, gh, gw, &union_scratch_, &uact_);
    for (int ly = 0; ly < gh; ++ly) {
      const std::size_t row = static_cast<std::size_t>(ly) * gw;
      for (int kk = uact_.off[ly]; kk < uact_.off[ly + 1]; ++kk) {
        const std::size_t ia = row + uact_.runs[kk].a;
        const int len = uact_.runs[kk].b - uact_.runs[kk].a;
        double* u = U_.data() + ia;
        folded_pass<4>(Rg_.data() + ia, 1, K.w.data() + R, R, len, u);
      }
    }
    for (int ly = R; ly < gh - R; ++ly) {
      for (int b = band_row_[ly]; b < band_row_[ly + 1]; ++b) {
        const std::size_t i = band_cells_[b];
        const int lx = static_cast<int>(i - static_cast<std::size_t>(ly) * gw);
        if (lx < R || lx >= gw - R) continue;
        double r = K.w[R] * U_[i];
        for (int nn = 1; nn <= R; ++nn) {
          const std::size_t step = static_cast<std::size_t>(nn) * gw;
          r += K.w[nn + R] * (U_[i - step] + U_[i + step]);
        }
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
    // J^T J of the output cells (float rows, gram_in_blocks).
    ParamMatrix H = gram_in_blocks(J_, n_model);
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


}  // namespace circlecal::model_fit_detail

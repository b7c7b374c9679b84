// model_fit's clutter mask (see model_fit.cpp for the method).
#include "locate/model_fit_mask.hpp"

#include "locate/model_fit_start.hpp"

namespace circlecal::model_fit_detail {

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
  // v, the pixel's grey from the background towards the dot grey, on whole rows of the
  // square (a loop that vectorises), three rows at a time: rows r - 1, r, r + 1 at r % 3.
  std::vector<double> vrows(3 * static_cast<std::size_t>(side));
  const auto fill_v = [&](int r) {
    const int y = w.y0 + r;
    const float* in = image.pixels.data() + static_cast<std::size_t>(y) * image.width + w.x0;
    double* out = vrows.data() + static_cast<std::size_t>(r % 3) * side;
    for (int q = 0; q < side; ++q) {
      const int px = w.x0 + q;
      out[q] = (in[q] - light.background(px, y)) / light.contrast(px, y);
    }
  };
  const auto v_row = [&](int r) { return vrows.data() + static_cast<std::size_t>(r % 3) * side; };
  if (height > 0) fill_v(0);
  // Seeds: dot-like pixels of the far zone. Along a row |M (p - c)|² is a quadratic in x,
  // so the row's part inside far_u is skipped as a whole.
  std::vector<std::uint8_t> seed;
  const Eigen::Vector2d m1 = M.col(0);
  const double a2 = m1.squaredNorm();
  for (int r = 0; r < height; ++r) {
    const int y = w.y0 + r;
    if (r + 1 < height) fill_v(r + 1);
    const double* v0 = v_row(r);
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
      if (!(v0[q] > 0.5)) continue;
      if (!(unit_d2(px, y) > far_u * far_u)) continue;
      bool s = false;
      if (r > 0 && q > 0 && r + 1 < height && q + 1 < side) {
        double sum = 0.0;
        for (int dr = -1; dr <= 1; ++dr) {
          const double* vr = v_row(r + dr);
          for (int dq = -1; dq <= 1; ++dq) sum += vr[q + dq];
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


}  // namespace circlecal::model_fit_detail

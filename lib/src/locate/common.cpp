#include "locate/common.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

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
  Window w{cx - half, cy - half, cx + half, cy + half};
  if (w.x0 < 0 || w.y0 < 0 || w.x1 >= image.width || w.y1 >= image.height)
    return fail(LocateStatus::touches_border, "the dot's neighbourhood leaves the image");
  for (int y = w.y0; y <= w.y1; ++y)
    for (int x = w.x0; x <= w.x1; ++x)
      if (!std::isfinite(image.at(x, y))) return fail(LocateStatus::invalid_input, "non-finite pixel near the dot");
  *window = w;
  return std::nullopt;
}

namespace {
double median(std::vector<float>* v) {
  if (v->empty()) return 0.0;
  auto mid = v->begin() + static_cast<std::ptrdiff_t>(v->size() / 2);
  std::nth_element(v->begin(), mid, v->end());
  return *mid;
}
}  // namespace

DotLevels estimate_levels(const GrayImage& image, const DotHint& hint) {
  std::vector<float> inner, ring;
  const double r = hint.radius_px;
  const double inner_r2 = 0.25 * r * r;
  const double ring_lo2 = (1.3 * r + 1.0) * (1.3 * r + 1.0), ring_hi2 = (1.55 * r + 1.5) * (1.55 * r + 1.5);
  const int half = static_cast<int>(std::ceil(1.55 * r)) + 2;
  const int cx = static_cast<int>(std::lround(hint.center_px.x()));
  const int cy = static_cast<int>(std::lround(hint.center_px.y()));
  for (int y = std::max(0, cy - half); y <= std::min(image.height - 1, cy + half); ++y) {
    const double dy = y - hint.center_px.y();
    for (int x = std::max(0, cx - half); x <= std::min(image.width - 1, cx + half); ++x) {
      const double dx = x - hint.center_px.x();
      const double d2 = dx * dx + dy * dy;
      if (d2 <= inner_r2) inner.push_back(image.at(x, y));
      else if (d2 >= ring_lo2 && d2 <= ring_hi2) ring.push_back(image.at(x, y));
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
  // The 3x3 Sobel operator (OpenCV's, vectorised) on the window, used in the annulus
  // [0.5, 1.6] x radius (+1 px) around the hint: the dot's rim.
  const int w = window.width(), h = window.height();
  const cv::Mat roi(h, w, CV_32F,
                    const_cast<float*>(&image.pixels[static_cast<std::size_t>(window.y0) * image.width + window.x0]),
                    static_cast<std::size_t>(image.width) * sizeof(float));
  cv::Mat gx, gy;
  cv::Sobel(roi, gx, CV_32F, 1, 0, 3, 1.0, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(roi, gy, CV_32F, 0, 1, 3, 1.0, 0.0, cv::BORDER_REPLICATE);
  const double r_in = 0.5 * hint.radius_px, r_out = 1.6 * hint.radius_px + 1.0;
  const double r_in2 = r_in * r_in, r_out2 = r_out * r_out;
  constexpr float kTan22_5 = 0.41421356f;
  const double outward = polarity == Polarity::light ? -1.0 : 1.0;
  struct Candidate {
    EdgePixel e;
    float mag2;
  };
  std::vector<Candidate> maxima;
  float max_mag2 = 0.0f;
  for (int j = 2; j < h - 2; ++j) {
    const double dy = window.y0 + j - hint.center_px.y();
    const double half = r_out2 - dy * dy;
    if (half < 0.0) continue;
    const double s = std::sqrt(half);
    const int i0 = std::max(2, static_cast<int>(std::floor(hint.center_px.x() - s)) - window.x0);
    const int i1 = std::min(w - 3, static_cast<int>(std::ceil(hint.center_px.x() + s)) - window.x0);
    const float* gx0 = gx.ptr<float>(j);
    const float* gy0 = gy.ptr<float>(j);
    const float* gxu = gx.ptr<float>(j - 1);
    const float* gyu = gy.ptr<float>(j - 1);
    const float* gxd = gx.ptr<float>(j + 1);
    const float* gyd = gy.ptr<float>(j + 1);
    auto m2 = [](const float* a, const float* b, int i) { return a[i] * a[i] + b[i] * b[i]; };
    for (int i = i0; i <= i1; ++i) {
      const double dx = window.x0 + i - hint.center_px.x();
      const double d2 = dx * dx + dy * dy;
      if (d2 < r_in2 || d2 > r_out2) continue;
      const float m = m2(gx0, gy0, i);
      max_mag2 = std::max(max_mag2, m);
      // Gradient towards the bright side: outward for a dark dot, inward for a light one.
      const double radial = (gx0[i] * dx + gy0[i] * dy) * outward;
      if (!(radial > 0.5 * std::sqrt(static_cast<double>(m) * d2))) continue;
      // Non-maximum suppression along the gradient, direction quantised to 4 axes; ties are
      // kept on both sides so that the choice has no bias.
      const float ax = std::abs(gx0[i]), ay = std::abs(gy0[i]);
      float a, b;
      if (ay <= kTan22_5 * ax) {
        a = m2(gx0, gy0, i - 1), b = m2(gx0, gy0, i + 1);
      } else if (ax <= kTan22_5 * ay) {
        a = m2(gxu, gyu, i), b = m2(gxd, gyd, i);
      } else if ((gx0[i] > 0) == (gy0[i] > 0)) {
        a = m2(gxu, gyu, i - 1), b = m2(gxd, gyd, i + 1);
      } else {
        a = m2(gxu, gyu, i + 1), b = m2(gxd, gyd, i - 1);
      }
      if (m >= a && m >= b && m > 0.0f) maxima.push_back({{window.x0 + i, window.y0 + j, gx0[i], gy0[i]}, m});
    }
  }
  std::vector<EdgePixel> edges;
  const float threshold2 = 0.0625f * max_mag2;  // magnitude above a quarter of the strongest
  for (const Candidate& c : maxima)
    if (c.mag2 >= threshold2) edges.push_back(c.e);
  return edges;
}

}  // namespace circlecal::locate_detail

#include "locate/common.hpp"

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
  const int half = static_cast<int>(std::ceil(1.55 * r)) + 1;
  const int cx = static_cast<int>(std::lround(hint.center_px.x()));
  const int cy = static_cast<int>(std::lround(hint.center_px.y()));
  for (int y = cy - half; y <= cy + half; ++y) {
    for (int x = cx - half; x <= cx + half; ++x) {
      if (!image.contains(x, y)) continue;
      const double d = std::hypot(x - hint.center_px.x(), y - hint.center_px.y());
      if (d <= 0.5 * r) inner.push_back(image.at(x, y));
      else if (d >= 1.3 * r + 1.0 && d <= 1.55 * r + 1.5) ring.push_back(image.at(x, y));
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
                                         bool thin) {
  const int w = window.width(), h = window.height();
  std::vector<double> gx(static_cast<std::size_t>(w) * h, 0.0), gy(gx.size(), 0.0), mag(gx.size(), 0.0);
  const double r_in = 0.5 * hint.radius_px, r_out = 1.6 * hint.radius_px + 1.0;
  double max_mag = 0.0;
  for (int j = 1; j < h - 1; ++j) {
    for (int i = 1; i < w - 1; ++i) {
      const int x = window.x0 + i, y = window.y0 + j;
      auto p = [&](int dx, int dy) { return static_cast<double>(image.at(x + dx, y + dy)); };
      const double sx = (p(1, -1) + 2 * p(1, 0) + p(1, 1)) - (p(-1, -1) + 2 * p(-1, 0) + p(-1, 1));
      const double sy = (p(-1, 1) + 2 * p(0, 1) + p(1, 1)) - (p(-1, -1) + 2 * p(0, -1) + p(1, -1));
      const std::size_t k = static_cast<std::size_t>(j) * w + i;
      gx[k] = sx;
      gy[k] = sy;
      mag[k] = std::hypot(sx, sy);
      const double d = std::hypot(x - hint.center_px.x(), y - hint.center_px.y());
      if (d >= r_in && d <= r_out) max_mag = std::max(max_mag, mag[k]);
    }
  }
  std::vector<EdgePixel> edges;
  if (max_mag <= 0.0) return edges;
  const double threshold = 0.25 * max_mag;
  for (int j = 2; j < h - 2; ++j) {
    for (int i = 2; i < w - 2; ++i) {
      const std::size_t k = static_cast<std::size_t>(j) * w + i;
      if (mag[k] < threshold) continue;
      const int x = window.x0 + i, y = window.y0 + j;
      const double d = std::hypot(x - hint.center_px.x(), y - hint.center_px.y());
      if (d < r_in || d > r_out) continue;
      if (thin) {
        // Non-maximum suppression along the gradient, direction quantised to 8 neighbours.
        const double angle = std::atan2(gy[k], gx[k]);
        const int oct = static_cast<int>(std::lround(angle / (M_PI / 4.0))) & 7;
        static const int kDx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
        static const int kDy[8] = {0, 1, 1, 1, 0, -1, -1, -1};
        const std::size_t a = static_cast<std::size_t>(j + kDy[oct]) * w + (i + kDx[oct]);
        const std::size_t b = static_cast<std::size_t>(j - kDy[oct]) * w + (i - kDx[oct]);
        if (!(mag[k] >= mag[a] && mag[k] >= mag[b])) continue;  // ties kept on both sides: no bias
      }
      edges.push_back({x, y, gx[k], gy[k]});
    }
  }
  return edges;
}

}  // namespace circlecal::locate_detail

// The edge-point locators: pixel-level circle fit, Lyvers + fit, the seed's circular-edge
// spatial-moment operator + fit, and the same edge points with an ellipse fit.
#include "locate/common.hpp"
#include "locate/fit.hpp"
#include "locate/locators.hpp"
#include "locate/moment_edges.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

namespace circlecal {
namespace {

using namespace locate_detail;

enum class EdgeSource { sobel_pixels, lyvers, circular };
enum class Shape { circle, ellipse };

class EdgeFitLocator final : public Locator {
 public:
  EdgeFitLocator(std::string name, EdgeSource source, Shape shape, const LocatorOptions& options)
      : name_(std::move(name)), source_(source), shape_(shape), options_(options) {}
  std::string_view name() const override { return name_; }

  // The circle or ellipse through the points, as an Ellipse.
  std::optional<Ellipse> fit_outline(const std::vector<Eigen::Vector2d>& points) const {
    if (shape_ == Shape::ellipse) return fit_ellipse_direct(points);
    const auto c = fit_circle_kasa(points);
    if (!c) return std::nullopt;
    return Ellipse{c->center, c->radius, c->radius, 0.0};
  }

  // Distance of p from the outline (Sampson's first-order approximation for ellipses).
  static double outline_distance(const Ellipse& e, const Eigen::Vector2d& p) {
    const double c = std::cos(e.angle_rad), s = std::sin(e.angle_rad);
    const Eigen::Vector2d d = p - e.center_px;
    const double u = c * d.x() + s * d.y(), v = -s * d.x() + c * d.y();
    const double a2 = e.semi_axis_a_px * e.semi_axis_a_px, b2 = e.semi_axis_b_px * e.semi_axis_b_px;
    const double f = u * u / a2 + v * v / b2 - 1.0;
    const double g = 2.0 * std::hypot(u / a2, v / b2);
    return g > 0.0 ? std::abs(f) / g : std::abs(f);
  }

  LocateResult locate(const GrayImage& image, const DotHint& hint) const override {
    Window window;
    DotLevels levels;
    if (auto failure = prepare(image, hint, options_, options_.mask_size / 2 + 3, &window, &levels)) return *failure;

    std::vector<Eigen::Vector2d> points;
    if (source_ == EdgeSource::sobel_pixels) {
      for (const EdgePixel& e : sobel_edge_pixels(image, hint, window, levels.polarity)) points.emplace_back(e.x, e.y);
    } else {
      points = moment_edge_points(image, hint, window, options_,
                                  source_ == EdgeSource::lyvers ? EdgeOperator::lyvers : EdgeOperator::circular,
                                  levels.polarity)
                   .points;
    }
    const std::size_t min_points = shape_ == Shape::circle ? 8 : 12;
    if (points.size() < min_points)
      return fail(LocateStatus::too_few_edge_points,
                  "only " + std::to_string(points.size()) + " edge points passed the acceptance test");

    // Fit, then drop the points far off the fitted outline (the rim of a neighbouring dot,
    // clutter) and fit once more: outliers beyond max(floor, 4 robust sigmas).
    std::optional<Ellipse> fit = fit_outline(points);
    if (fit) {
      std::vector<double> residuals;
      for (const auto& p : points) residuals.push_back(outline_distance(*fit, p));
      std::vector<double> sorted = residuals;
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
      // Pixel-level points are off by up to ~0.7 px by construction: a tighter floor would
      // drop real edge points unevenly.
      const double floor_px = source_ == EdgeSource::sobel_pixels ? 1.0 : 0.5;
      const double limit = std::max(floor_px, 4.0 * 1.4826 * sorted[sorted.size() / 2]);
      std::vector<Eigen::Vector2d> kept;
      for (std::size_t i = 0; i < points.size(); ++i)
        if (residuals[i] <= limit) kept.push_back(points[i]);
      if (kept.size() < points.size() && kept.size() >= min_points) {
        points.swap(kept);
        fit = fit_outline(points);
      }
    }
    if (!fit)
      return fail(LocateStatus::did_not_converge,
                  shape_ == Shape::circle ? "circle fit failed (degenerate edge points)"
                                          : "ellipse fit failed (edge points are not an ellipse)");
    LocateResult r = circle_result(fit->center_px, std::sqrt(fit->semi_axis_a_px * fit->semi_axis_b_px), levels);
    r.ellipse = *fit;
    r.edge_points = static_cast<int>(points.size());
    if ((r.center_px - hint.center_px).norm() > hint.radius_px || !(r.radius_px > 0.3 * hint.radius_px) ||
        !(r.radius_px < 3.0 * hint.radius_px))
      return fail(LocateStatus::did_not_converge, "the fit moved away from the hinted dot");
    return r;
  }

 private:
  std::string name_;
  EdgeSource source_;
  Shape shape_;
  LocatorOptions options_;
};

}  // namespace

std::unique_ptr<Locator> make_circle_fit_locator(const LocatorOptions& options) {
  return std::make_unique<EdgeFitLocator>("circle_fit", EdgeSource::sobel_pixels, Shape::circle, options);
}
std::unique_ptr<Locator> make_lyvers_locator(const LocatorOptions& options) {
  return std::make_unique<EdgeFitLocator>("lyvers", EdgeSource::lyvers, Shape::circle, options);
}
std::unique_ptr<Locator> make_spatial_moment_locator(const LocatorOptions& options) {
  return std::make_unique<EdgeFitLocator>("spatial_moment", EdgeSource::circular, Shape::circle, options);
}
std::unique_ptr<Locator> make_ellipse_moment_locator(const LocatorOptions& options) {
  return std::make_unique<EdgeFitLocator>("ellipse_moment", EdgeSource::circular, Shape::ellipse, options);
}

}  // namespace circlecal

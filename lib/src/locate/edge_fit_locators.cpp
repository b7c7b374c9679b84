// The edge-point locators: pixel-level circle fit, Lyvers + fit, the seed's circular-edge
// spatial-moment operator + fit, and the same edge points with an ellipse fit.
#include "locate/common.hpp"
#include "locate/fit.hpp"
#include "locate/locators.hpp"
#include "locate/moment_edges.hpp"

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

  LocateResult locate(const GrayImage& image, const DotHint& hint) const override {
    Window window;
    DotLevels levels;
    if (auto failure = prepare(image, hint, options_, options_.mask_size / 2 + 3, &window, &levels)) return *failure;

    std::vector<Eigen::Vector2d> points;
    if (source_ == EdgeSource::sobel_pixels) {
      for (const EdgePixel& e : sobel_edge_pixels(image, hint, window)) points.emplace_back(e.x, e.y);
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

    LocateResult r;
    if (shape_ == Shape::circle) {
      const auto fit = fit_circle_kasa(points);
      if (!fit) return fail(LocateStatus::did_not_converge, "circle fit failed (degenerate edge points)");
      r = circle_result(fit->center, fit->radius, levels);
    } else {
      const auto fit = fit_ellipse_direct(points);
      if (!fit) return fail(LocateStatus::did_not_converge, "ellipse fit failed (edge points are not an ellipse)");
      r = circle_result(fit->center_px, std::sqrt(fit->semi_axis_a_px * fit->semi_axis_b_px), levels);
      r.ellipse = *fit;
    }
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

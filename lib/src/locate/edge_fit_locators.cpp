// The edge-point locators: pixel-level circle fit, Lyvers + fit, the seed's circular-edge
// spatial-moment operator + fit, the same edge points with an ellipse fit, and with the
// area centroid of the closed contour they trace ("edge_centroid").
//
// edge_centroid. The bias model predicts the area centroid of the dot's region, which for
// a dot bent by lens distortion is not the centre of any ellipse. The contour is the fitted
// ellipse E (centre c, axes a, b, rotation R) plus a normal offset d(t) at each parametric
// angle t, p(t) = c + R (a cos t, b sin t): d is the edge points' signed distance from E,
// fitted by a Fourier series of order <= 4 (least squares). By Green's theorem the region's
// first moment changes by the boundary integral of (p - c) d ds when the boundary moves out
// by d, so to first order in d
//   centroid = c + ∮ (p(t) - c) d(t) |p'(t)| dt / (pi a b + ∮ d |p'(t)| dt),
// integrated at 256 angles. Edges are insensitive to smooth light (the operator's k and h
// are local), and an even bias of the edge operator (its curvature bias, the same at t and
// t + pi) has no first moment, so it leaves the centroid alone.
#include "locate/common.hpp"
#include "locate/fit.hpp"
#include "locate/locators.hpp"
#include "locate/moment_edges.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <optional>

namespace circlecal {
namespace {

using namespace locate_detail;

enum class EdgeSource { sobel_pixels, lyvers, circular };
enum class Shape { circle, ellipse, contour };

// The contour's area centroid from the ellipse and the points' normal offsets (above);
// nullopt when the points do not support the series.
std::optional<Eigen::Vector2d> contour_centroid(const Ellipse& e, const std::vector<Eigen::Vector2d>& points) {
  const double cr = std::cos(e.angle_rad), sr = std::sin(e.angle_rad);
  const double a = e.semi_axis_a_px, b = e.semi_axis_b_px;
  const int n = static_cast<int>(points.size());
  // Order 4 needs 9 coefficients; fewer points get a lower order (0 at 3 points or fewer).
  const int order = std::clamp((n - 4) / 4, 0, 4);
  const int m = 2 * order + 1;
  Eigen::MatrixXd A(n, m);
  Eigen::VectorXd d(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d q = points[i] - e.center_px;
    const double u = cr * q.x() + sr * q.y(), v = -sr * q.x() + cr * q.y();
    const double t = std::atan2(v / b, u / a);
    // Signed normal distance (Sampson), positive outside.
    const double f = u * u / (a * a) + v * v / (b * b) - 1.0;
    const double g = 2.0 * std::hypot(u / (a * a), v / (b * b));
    d[i] = g > 0.0 ? f / g : 0.0;
    A(i, 0) = 1.0;
    for (int k = 1; k <= order; ++k) {
      A(i, 2 * k - 1) = std::cos(k * t);
      A(i, 2 * k) = std::sin(k * t);
    }
  }
  const Eigen::VectorXd coef = A.colPivHouseholderQr().solve(d);
  if (!coef.allFinite()) return std::nullopt;
  constexpr int kSamples = 256;
  Eigen::Vector2d moment(0.0, 0.0);
  double area = M_PI * a * b;
  for (int j = 0; j < kSamples; ++j) {
    const double t = 2.0 * M_PI * (j + 0.5) / kSamples;
    double dt = coef[0];
    for (int k = 1; k <= order; ++k) dt += coef[2 * k - 1] * std::cos(k * t) + coef[2 * k] * std::sin(k * t);
    const double pu = a * std::cos(t), pv = b * std::sin(t);
    const double ds = std::hypot(a * std::sin(t), b * std::cos(t)) * (2.0 * M_PI / kSamples);
    moment += Eigen::Vector2d(cr * pu - sr * pv, sr * pu + cr * pv) * (dt * ds);
    area += dt * ds;
  }
  if (!(area > 0.0)) return std::nullopt;
  return Eigen::Vector2d(e.center_px + moment / area);
}

class EdgeFitLocator final : public Locator {
 public:
  EdgeFitLocator(std::string name, EdgeSource source, Shape shape, const LocatorOptions& options)
      : name_(std::move(name)), source_(source), shape_(shape), options_(options) {}
  std::string_view name() const override { return name_; }

  // The circle or ellipse through the points, as an Ellipse.
  std::optional<Ellipse> fit_outline(const std::vector<Eigen::Vector2d>& points) const {
    if (shape_ != Shape::circle) return fit_ellipse_direct(points);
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
    if (shape_ == Shape::contour) {
      const auto centroid = contour_centroid(*fit, points);
      if (!centroid) return fail(LocateStatus::did_not_converge, "the contour's offsets do not fit a Fourier series");
      r.center_px = *centroid;
    }
    r.edge_points = static_cast<int>(points.size());
    if ((r.center_px - hint.center_px).norm() > hint.radius_px || !(r.radius_px > 0.3 * hint.radius_px) ||
        !(r.radius_px < 3.0 * hint.radius_px))
      return fail(LocateStatus::did_not_converge, "the fit moved away from the hinted dot");
    if (auto cut = check_outline_inside(image, r.ellipse, kBorderMarginPx)) return *cut;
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
std::unique_ptr<Locator> make_edge_centroid_locator(const LocatorOptions& options) {
  return std::make_unique<EdgeFitLocator>("edge_centroid", EdgeSource::circular, Shape::contour, options);
}
std::unique_ptr<Locator> make_ellipse_moment_locator(const LocatorOptions& options) {
  return std::make_unique<EdgeFitLocator>("ellipse_moment", EdgeSource::circular, Shape::ellipse, options);
}

}  // namespace circlecal

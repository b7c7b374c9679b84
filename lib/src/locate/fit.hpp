#pragma once
// Least-squares fits of sub-pixel edge points. Private to the library.

#include <circlecal/locate.hpp>

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace circlecal::locate_detail {

struct CircleFit {
  Eigen::Vector2d center{0.0, 0.0};
  double radius = 0.0;
};

// Kasa's algebraic circle fit, the seed's eq. (11), solved on centred coordinates for
// conditioning. nullopt with fewer than 3 points or collinear points.
std::optional<CircleFit> fit_circle_kasa(const std::vector<Eigen::Vector2d>& points);

// Direct least-squares ellipse fit (Fitzgibbon, Pilu, Fisher 1999, in Halir and Flusser's
// numerically stable form), on centred and scaled coordinates. nullopt with fewer than 6
// points or when the conic is not an ellipse.
std::optional<Ellipse> fit_ellipse_direct(const std::vector<Eigen::Vector2d>& points);

}  // namespace circlecal::locate_detail

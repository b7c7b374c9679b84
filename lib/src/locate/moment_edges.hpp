#pragma once
// Sub-pixel edge points of a dot from a spatial-moment operator on its Sobel edge pixels.

#include "locate/common.hpp"

#include <Eigen/Core>
#include <vector>

namespace circlecal::locate_detail {

enum class EdgeOperator { lyvers, circular };

struct MomentEdgePoints {
  std::vector<Eigen::Vector2d> points;
  int candidates = 0;  // edge pixels tried
};

// Runs the operator on every thresholded Sobel edge pixel of the dot and keeps the points
// that pass the seed's acceptance test (|k| > T, |l| < sqrt(2)/n).
MomentEdgePoints moment_edge_points(const GrayImage& image, const DotHint& hint, const Window& window,
                                    const LocatorOptions& options, EdgeOperator op, Polarity polarity);

}  // namespace circlecal::locate_detail

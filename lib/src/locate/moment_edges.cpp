#include "locate/moment_edges.hpp"

#include "locate/moments.hpp"

#include <cmath>

namespace circlecal::locate_detail {

MomentEdgePoints moment_edge_points(const GrayImage& image, const DotHint& hint, const Window& window,
                                    const LocatorOptions& options, EdgeOperator op, Polarity polarity) {
  MomentEdgePoints out;
  const int n = options.mask_size;
  const int half = n / 2;
  const auto& masks = moments::moment_masks(n);
  // Curvature of the dot's outline in normalised mask units; its sign follows the bright
  // side: a dark dot bends away from it, a light dot towards it.
  const double c_abs = std::min(0.95, (0.5 * n) / std::max(hint.radius_px, 1.0));
  const double c_guess = polarity == Polarity::dark ? -c_abs : c_abs;
  const std::vector<EdgePixel> edges = sobel_edge_pixels(image, hint, window, polarity);
  out.points.reserve(edges.size());
  for (const EdgePixel& e : edges) {
    if (e.x - half < 0 || e.y - half < 0 || e.x + half >= image.width || e.y + half >= image.height) continue;
    ++out.candidates;
    const moments::Moments m = moments::compute_moments(image, e.x, e.y, masks);
    const moments::EdgeEstimate est = op == EdgeOperator::lyvers ? moments::lyvers_edge(m, e.x, e.y, n)
                                                                 : moments::circular_edge(m, e.x, e.y, n, c_guess);
    if (!moments::edge_accepted(est, n, options.min_contrast)) continue;
    if (!est.point_px.allFinite()) continue;
    out.points.push_back(est.point_px);
  }
  return out;
}

}  // namespace circlecal::locate_detail

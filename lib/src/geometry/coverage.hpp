#pragma once
// Exact pixel-coverage geometry shared by the renderer (synth/) and the model-fitting
// locator (locate/model_fit.cpp). Pixel (x, y) is the square [x-0.5, x+0.5] x [y-0.5, y+0.5].

#include <Eigen/Core>
#include <vector>

namespace circlecal::coverage {

// Area of the disk (centre c, radius r) inside the axis-aligned rectangle
// [x0, x1] x [y0, y1], analytic (exact to rounding).
double disk_rectangle_area(const Eigen::Vector2d& c, double r, double x0, double x1, double y0, double y1);

// Fraction of pixel (x, y)'s square covered by the disk, in [0, 1].
double disk_pixel_coverage(const Eigen::Vector2d& c, double r, int x, int y);

// Area of the intersection of the disk (centre c, radius r) with a convex polygon
// (vertices in either orientation), analytic.
double disk_convex_polygon_area(const Eigen::Vector2d& c, double r, const std::vector<Eigen::Vector2d>& polygon);

// Fraction of pixel (x, y) covered by the ellipse {p : |A^{-1}(p - c)| <= 1}, A a 2x2
// non-singular matrix (the ellipse is A times the unit disk, shifted by c). Exact: the pixel
// square is mapped through A^{-1} to a parallelogram and intersected with the unit disk.
double ellipse_pixel_coverage(const Eigen::Vector2d& c, const Eigen::Matrix2d& A, int x, int y);

namespace detail {
// Exact coverage of the pixel whose centre maps to q = A^{-1}(p - c) (M = A^{-1}), with its
// derivatives with respect to c and the entries of A (either may be null). Used by the
// model-fitting locator.
double ellipse_coverage_unit_frame(const Eigen::Vector2d& q, const Eigen::Matrix2d& M, const Eigen::Matrix2d& A,
                                   Eigen::Vector2d* d_center, Eigen::Matrix2d* d_matrix);
// ellipse_pixel_coverage past its checks of A and c: the pixel mapped to q = M (p - c), with
// M = A^{-1} and rho = mapped_pixel_radius(M) computed once for many pixels.
double mapped_pixel_radius(const Eigen::Matrix2d& M);
double mapped_pixel_coverage(const Eigen::Vector2d& q, const Eigen::Matrix2d& M, const Eigen::Matrix2d& A, double rho);
}  // namespace detail

// Exact area coverage of a closed polygon, accumulated into a dense coverage buffer:
// coverage[(y - y0) * w + (x - x0)] += fraction of pixel (x, y) inside the polygon, for the
// pixels of the window [x0, x0+w) x [y0, y0+h). The polygon may be in either orientation;
// it must lie inside the window's squares. Exact for the polygon (a sparse-scanline
// signed-area accumulation), so the only error against a curved outline is the polygon's.
void accumulate_polygon_coverage(const std::vector<Eigen::Vector2d>& polygon, int x0, int y0, int w, int h,
                                 std::vector<double>* coverage);

// Shoelace area of a closed polygon: positive for vertices counter-clockwise in a y-up
// frame, i.e. clockwise on screen (y down); the absolute value is the area. And its area
// centroid.
double polygon_signed_area(const std::vector<Eigen::Vector2d>& polygon);
Eigen::Vector2d polygon_centroid(const std::vector<Eigen::Vector2d>& polygon);

}  // namespace circlecal::coverage

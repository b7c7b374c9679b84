#pragma once
// Spatial-moment edge operators (the seed paper, ../shared/seed/NOTES.md):
// exact moment masks for any odd n, Lyvers' straight-edge operator, and the seed's
// circular-edge operator solved in the signed-curvature parametrisation.
//
// Mask coordinates: for a mask of odd diameter n centred on pixel (x, y), cell (i, j)
// (row i, column j, 0-based) is the pixel (x + j - (n-1)/2, y + i - (n-1)/2). Normalised
// coordinates are u = (X - x) / (n/2), v = (Y - y) / (n/2), in image axes (x right, y down),
// so the mask is the unit disk. Cell (i, j) of mask pq holds the exact integral of u^p v^q
// over (that cell's square in normalised units) intersected with the unit disk.

#include <circlecal/image.hpp>

#include <Eigen/Core>
#include <vector>

namespace circlecal::moments {

struct MomentMasks {
  int n = 0;
  // n*n row-major masks.
  std::vector<double> m00, m10, m01, m20, m11, m02;
};

// Exact masks for odd n >= 3; cached, thread-safe.
const MomentMasks& moment_masks(int n);

struct Moments {
  double m00 = 0, m10 = 0, m01 = 0, m20 = 0, m11 = 0, m02 = 0;
};

// The six correlations at pixel (x, y). Precondition: the n x n window is inside the image.
Moments compute_moments(const GrayImage& image, int x, int y, const MomentMasks& masks);

struct EdgeEstimate {
  bool solved = false;       // the equations had a solution
  Eigen::Vector2d normal{1.0, 0.0};  // unit edge normal (M10, M01) / |.|: points to the brighter side
  double l = 0.0;            // signed distance mask centre -> edge along the normal, normalised
  double k = 0.0;            // grey step across the edge (sign per the circular model's case)
  double h = 0.0;            // grey on the reference side
  double curvature = 0.0;    // signed curvature c = 1/R in normalised units (0 for Lyvers)
  double cos_phi = 1.0;      // cos of the angle phi where the arc meets the unit circle (x* of moments.cpp)
  Eigen::Vector2d point_px{0.0, 0.0};  // sub-pixel edge point, eq. (10)
};

// Lyvers' straight-edge operator at pixel (x, y) (NOTES.md step 2a).
EdgeEstimate lyvers_edge(const Moments& m, int x, int y, int n);

// The seed's circular-edge operator (NOTES.md step 2b), Newton on (curvature, l) from
// curvature_guess (normalised units, e.g. +-(n/2)/radius_px) and Lyvers' l.
EdgeEstimate circular_edge(const Moments& m, int x, int y, int n, double curvature_guess);

// The seed's acceptance test: |k| > min_contrast and |l| < sqrt(2)/n.
bool edge_accepted(const EdgeEstimate& e, int n, double min_contrast);

// Analytic (quadrature to ~1e-13) moments of the circular-edge model in the rotated frame
// (theta = 0): grey h on the unit disk, plus k on the part of the disk right of the arc
// x = l + c y^2 / (1 + sqrt(1 - c^2 y^2)). For tests and for the solver.
Moments circular_edge_model_moments(double curvature, double l, double h, double k);

}  // namespace circlecal::moments

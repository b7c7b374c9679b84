#pragma once
// model_fit's start: threshold, connected component, moments, edge width; and the
// helpers the mask shares (model_fit_start.cpp). Private to the library.

#include "locate/model_fit_model.hpp"

namespace circlecal::model_fit_detail {

// Labels of the square's pixels: 0 background class, 1 the 4-connected component of the
// dot class containing the seed, 2 other pixels of the dot class.
struct Labels {
  std::vector<std::uint8_t> label;
  int count = 0;            // pixels labelled 1
  bool touches_edge = false;
  int bx0 = 0, by0 = 0, bx1 = -1, by1 = -1;  // bounding box of label 1 (image coordinates)
  double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0, syy = 0.0;  // label 1's moments about the seed
  int seed_x = 0, seed_y = 0;
};

// An ellipse by centre, semi-axes and angle; and its inverse matrix (the unit-disk frame).
struct EllipseGuess {
  Eigen::Vector2d c{0.0, 0.0};
  double a = 0.0, b = 0.0, angle = 0.0;
  Eigen::Matrix2d inverse() const {
    Params x = Params::Zero();
    set_axes(a, b, angle, &x);
    return matrix_of(x).inverse();
  }
};

double otsu_threshold(const GrayImage& image, const Window& s, double lo, double hi);
Labels label_component(const GrayImage& image, const Window& s, double threshold, bool dark, int seed_x, int seed_y);
// Chessboard dilation by r of a side x height image of flags given as runs per row (rows
// [0, height), runs within [0, side)): each run widened by r along its row, then their
// union over rows [y - r, y + r] (window_union, the model's dilation of runs down the
// columns). scratch: window_union's.
void dilate_runs(const RowRuns& in, int side, int height, int r, std::vector<std::uint64_t>* scratch, RowRuns* out);
Window square_around(long ix, long iy, int half);
bool ellipse_of_moments(const Eigen::Vector2d& c, double cxx, double cxy, double cyy, EllipseGuess* e);
bool component_ellipse(const Labels& L, EllipseGuess* e);
bool grey_ellipse(const GrayImage& image, const Window& sub, const Window& search, const Labels& labels, double h,
                  double k, const EllipseGuess& ref, double pad, double blur_variance, EllipseGuess* out);
double edge_sigma(const GrayImage& image, const Window& sub, const Window& search, const Labels& labels, double h,
                  double k, const EllipseGuess& e, double band);

}  // namespace circlecal::model_fit_detail

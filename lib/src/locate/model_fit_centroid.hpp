#pragma once
// model_centroid's correction (model_fit_centroid.cpp). Private to the library.

#include "locate/model_fit_model.hpp"

namespace circlecal::model_fit_detail {

// ---------------------------------------------------------------------------------------
// "model_centroid": the fitted model's centre moved to the area centroid of the dot.
//
// For an ellipse the fitted centre is the region's centroid. A dot bent by lens distortion
// is not an ellipse, and a least-squares ellipse then centres elsewhere, by a second-order
// amount (up to ~0.03 px for a 60-px dot in the corner of a strong lens, docs/bias_model.md).
// The centroid of the region S follows from the fit's residual r = I - M: blurring keeps
// first moments, and M is symmetric about the fitted centre c, so
//   c_S - c = sum_p (p - c) r(p) / (k * area),
// summed over the band where S and the fitted ellipse differ (the boundary +- 0.5 px +
// 2.5 sigma + 1% of the semi-major axis; its noise is that of a centroid over the band
// only, ~1.4x the fit's own, docs/locator_benchmark.md). The
// calibration's bias model predicts exactly this centroid (circlecal/circle_image.hpp).
// Returns false (no correction) when the band leaves the image, holds clutter, or a ring
// just beyond it is not background (a neighbour's edge close enough to reach the band).
// `sums` are the fit window's (Model::row_sums), fit_spans the fit's pixels.
bool centroid_correction(const GrayImage& image, const Params& x, const RowSums& sums,
                         const std::vector<Span>& fit_spans, Eigen::Vector2d* delta);

}  // namespace circlecal::model_fit_detail

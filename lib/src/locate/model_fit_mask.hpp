#pragma once
// model_fit's clutter mask (model_fit_mask.cpp). Private to the library.

#include "locate/model_fit_model.hpp"

namespace circlecal::model_fit_detail {

// Pixels of the square to leave out of the fit: clutter (neighbouring dots, a board edge)
// well outside the ellipse of x. Seeds: pixels more than 3 + 2σ px outside the ellipse that,
// averaged over 3x3 (robust to noise), are more than halfway from the background grey to the
// dot grey, looked for in the square grown by the dilation and one pixel (within the image:
// a neighbour cut by the square's edge is seeded from its part beyond it). The seeds are
// dilated by 2 + ceil(2σ) px (a chessboard dilation: the neighbour's own blurred edge), not
// closer than 1 + σ px to the ellipse. *mask is square-sized (row-major, 1 = left out), or
// empty when there is no seed (nothing is left out); it is exact on the fit disc, the only
// pixels the fit reads (seeds that cannot reach the disc are not looked for, so the
// square's corners beyond it may miss some clutter).
void build_mask(const GrayImage& image, const Window& w, const Params& x, std::vector<std::uint8_t>* mask);

}  // namespace circlecal::model_fit_detail

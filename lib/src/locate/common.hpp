#pragma once
// Plumbing shared by the locators: hint checks, grey levels and polarity, Sobel edge
// pixels around a dot. Private to the library.

#include <circlecal/image.hpp>
#include <circlecal/locate.hpp>

#include <optional>
#include <vector>

namespace circlecal::locate_detail {

// Integer window [x0, x1] x [y0, y1] (inclusive) of pixels.
struct Window {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
  int width() const { return x1 - x0 + 1; }
  int height() const { return y1 - y0 + 1; }
};

// Checks the image and hint and returns the analysis window of half-size
// window_scale * radius + extra_px around the hint, clipped to the image; on failure, a
// result with the status (touches_border only when the dot's core is cut).
// Neighbours and clutter inside the window are each locator's to leave out (edge direction
// and outlier tests, connected components), not a reason to refuse the dot.
std::optional<LocateResult> check_input(const GrayImage& image, const DotHint& hint, const LocatorOptions& options,
                                        int extra_px, Window* window);

// touches_border unless the outline, grown by margin_px (the blur and 2 px of background),
// lies inside the image: the one refusal at the border, after a fit.
std::optional<LocateResult> check_outline_inside(const GrayImage& image, const Ellipse& outline, double margin_px);
constexpr double kBorderMarginPx = 1.0;  // a pixel of background beyond the outline

struct DotLevels {
  double dot = 0.0;         // grey inside the dot (median of the inner disk)
  double background = 0.0;  // grey around it (median of a ring outside)
  Polarity polarity = Polarity::dark;
  double contrast() const { return dot > background ? dot - background : background - dot; }
};

// Estimates the dot and background greys; polarity from the hint unless automatic.
DotLevels estimate_levels(const GrayImage& image, const DotHint& hint);

// Pixel-level edge pixels of the dot from the 3x3 Sobel operator: pixels in the annulus
// [0.5, 1.6] x radius around the hint that are local maxima of the gradient magnitude along
// the gradient (non-maximum suppression, one pixel per boundary crossing) and above a
// quarter of the strongest magnitude in the annulus, whose gradient points the way the
// polarity says (within 60 degrees of radially outward for a dark dot, inward for a light
// one): the near edges of neighbouring dots point the other way and are left out.
struct EdgePixel {
  int x = 0, y = 0;
  double gx = 0.0, gy = 0.0;
};
std::vector<EdgePixel> sobel_edge_pixels(const GrayImage& image, const DotHint& hint, const Window& window,
                                         Polarity polarity);

// check_input(), then the grey levels, failing with no_contrast below min_contrast: the
// common prologue of the locators.
std::optional<LocateResult> prepare(const GrayImage& image, const DotHint& hint, const LocatorOptions& options,
                                    int extra_px, Window* window, DotLevels* levels);

// Result helpers.
LocateResult fail(LocateStatus status, std::string message);
// An ok result for a circle of the given centre and radius.
LocateResult circle_result(const Eigen::Vector2d& center_px, double radius_px, const DotLevels& levels);

}  // namespace circlecal::locate_detail

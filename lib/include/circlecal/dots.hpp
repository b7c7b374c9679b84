#pragma once
// Candidate dots in a whole image: the "image -> dots" arrow of the pipeline.
//
// Every dot of a circle-grid target, dark, light or either (decided per image), from 3 px
// radius to a quarter of the image, under uneven light, perspective and distortion; close
// dots stay apart. Shape filters (not size) reject most clutter; some may remain, for the
// grid ordering to reject. Method: lib/src/grid/dots.cpp.

#include <circlecal/image.hpp>
#include <circlecal/locate.hpp>

#include <string>
#include <vector>

namespace circlecal {

struct DotCandidateOptions {
  Polarity polarity = Polarity::automatic;
  double min_radius_px = 3.0;        // radius = sqrt(a b) of the moment ellipse
  double max_radius_px = 0.0;        // 0: a quarter of the image's smaller side
  double min_fill = 0.80;            // region area / area of its fitted ellipse
  double max_fill = 1.15;
  double min_convexity = 0.95;       // region pixels / pixels inside the convex hull of
                                     // their centres (1 for any digitised convex shape)
  double max_axis_ratio = 6.0;       // ellipse major / minor semi-axis
  double min_contrast = 8.0;         // grey levels a dot pixel lies beyond its local mean
  double max_ellipse_mismatch = 0.10;  // 1 - IoU of region and fitted ellipse, beyond a
                                       // pixelation allowance of 0.6 / radius
  bool IsValid(std::string* error) const;
};

struct DotCandidate {
  DotHint hint;           // centre, radius sqrt(a b) and polarity for a locator
  Ellipse ellipse;        // moment ellipse of the region (thresholded halfway between
                          // the dot's and its background's grey)
  double area_px = 0.0;   // region area, pixels
};

struct DotCandidateResult {
  std::vector<DotCandidate> dots;  // sorted by y, then x; one polarity
  std::string message;             // why there are none, for invalid input
};

DotCandidateResult find_dot_candidates(const GrayImage& image, const DotCandidateOptions& options);

}  // namespace circlecal

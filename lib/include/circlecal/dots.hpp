#pragma once
// Candidate dots in a whole image: the "image -> dots" arrow of the pipeline.

#include <circlecal/image.hpp>
#include <circlecal/locate.hpp>

#include <string>
#include <vector>

namespace circlecal {

struct DotCandidateOptions {
  Polarity polarity = Polarity::automatic;
  double min_radius_px = 3.0;
  double max_radius_px = 0.0;        // 0: a quarter of the image's smaller side
  double min_fill = 0.80;            // region area / area of its fitted ellipse
  double max_fill = 1.15;
  double min_convexity = 0.95;       // region area / convex hull area
  double max_axis_ratio = 6.0;       // ellipse major / minor semi-axis
  double min_contrast = 8.0;         // grey levels a dot pixel lies beyond its local mean
  double max_ellipse_mismatch = 0.10;  // 1 - IoU of region and fitted ellipse, beyond the
                                       // pixelation allowance of 0.6 / radius
  bool IsValid(std::string* error) const;
};

struct DotCandidate {
  DotHint hint;           // centre, radius and polarity for a locator
  Ellipse ellipse;        // moment ellipse of the thresholded region
  double area_px = 0.0;   // thresholded region area
};

struct DotCandidateResult {
  std::vector<DotCandidate> dots;  // sorted by y, then x
  std::string message;
};

DotCandidateResult find_dot_candidates(const GrayImage& image, const DotCandidateOptions& options);

}  // namespace circlecal

#pragma once
// The candidate search (dots.cpp) in its two parts: what depends on the image only (the
// 8-bit image, its pyramid and local means: about half the work) and what depends on the
// polarity. detect_grid prepares an image once and searches it for one polarity, or for
// both under Polarity::automatic, without computing the shared part twice.

#include <circlecal/dots.hpp>

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace circlecal::grid_detail {

// Radius band of one analysis, in the pixels being analysed.
struct RadiusBand {
  double min_r = 0, max_r = 0;
};

struct DotSearch {
  DotCandidateOptions options;
  double max_radius_px = 0.0;    // options.max_radius_px, or its default for this image
  std::vector<cv::Mat> pyramid;  // level l: the image in 8 bits, 2^l x 2^l pixel means
  std::vector<cv::Mat> means;    // level l's local means; empty: the level is not searched
  std::vector<RadiusBand> bands; // level l's radius band, in its pixels
  std::string message;           // not empty: nothing to search (invalid options or image)
};

DotSearch prepare_dot_search(const GrayImage& image, const DotCandidateOptions& options);

// The candidates of one polarity (dark or light), sorted as find_dot_candidates sorts them.
DotCandidateResult search_dots(const DotSearch& search, Polarity polarity);

}  // namespace circlecal::grid_detail

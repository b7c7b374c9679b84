#pragma once
// Circle-grid detection: candidate dots -> ordered grid -> sub-pixel centres.
//
// The ordering never guesses: it returns found only when the grid is completely and
// unambiguously there; otherwise a status that says what was found ("found 37 of 40 dots").
// Canonical point order and object points: docs/conventions.md.

#include <circlecal/dots.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/image.hpp>
#include <circlecal/locate.hpp>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace circlecal {

enum class GridStatus {
  found,
  no_dots,         // no candidate dots at all
  incomplete,      // a lattice of dots, but fewer than the grid has (cut by the border, occluded)
  size_mismatch,   // a lattice with more dots, or another shape, than the grid given
  ambiguous,       // more than one complete grid
  locate_failed,   // ordered, but the sub-pixel locator failed on some dot
  invalid_input,   // empty image, invalid options
  too_many_candidates,  // more candidate dots than GridOrderOptions::max_candidates: not ordered
};

const char* to_string(GridStatus status);

struct GridOrderOptions {
  // A dot predicted from its neighbours matches a candidate within this fraction of the
  // local spacing.
  double max_prediction_error = 0.30;
  // Neighbouring dots' radii may differ by at most this factor (perspective, distortion).
  double max_radius_ratio = 1.8;
  // More usable candidates than this (or than 4x the grid's points, if that is larger) are
  // not ordered: status too_many_candidates. Ordering is linear in the candidates; this
  // bounds the time on texture or clutter (100,000 tiny blobs) at a few seconds.
  int max_candidates = 20000;
  bool IsValid(std::string* error) const;
};

struct GridOrderResult {
  GridStatus status = GridStatus::no_dots;
  std::string message;          // what was found, for a person
  std::vector<int> dot_index;   // canonical point order -> index into the candidates; cols*rows when found
  int lattice_dots = 0;         // dots in the largest consistent lattice component
  bool found() const { return status == GridStatus::found; }
};

// Orders candidate dots into the grid (kind, cols, rows of `grid`; spacing and radius unused).
GridOrderResult order_grid(const std::vector<DotCandidate>& dots, const GridSpec& grid,
                           const GridOrderOptions& options = {});

struct GridDetectOptions {
  DotCandidateOptions candidates;
  GridOrderOptions order;
  std::string locator;  // registered name; empty: default_locator_name()
  // Used for a dot where `locator` fails (a safety net, e.g. for a fit that does not
  // converge); empty: none, the grid is then locate_failed. The number of dots it located
  // is GridObservation::fallback_dots.
  std::string fallback_locator = "ellipse_moment";
  LocatorOptions locator_options;
  bool IsValid(std::string* error) const;
};

struct GridTimings {
  double candidates_s = 0.0, order_s = 0.0, locate_s = 0.0;
};

struct GridObservation {
  GridStatus status = GridStatus::no_dots;
  std::string message;
  std::vector<Eigen::Vector2d> points_px;  // canonical order, cols*rows when found
  std::vector<LocateResult> located;       // per point, canonical order
  std::vector<DotCandidate> dots;          // the candidate behind each point; all candidates when not ordered
  int candidates = 0;                      // candidate dots in the image
  int lattice_dots = 0;
  int fallback_dots = 0;                   // dots located by the fallback locator
  GridTimings timings;
  bool found() const { return status == GridStatus::found; }
};

GridObservation detect_grid(const GrayImage& image, const GridSpec& grid, const GridDetectOptions& options);

}  // namespace circlecal

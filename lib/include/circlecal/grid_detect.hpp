#pragma once
// Circle-grid detection: candidate dots -> ordered grid -> sub-pixel centres.
//
// The ordering never guesses: it returns found when the grid is completely and unambiguously
// there, partial when only some dots were found but the grid index of every one of them is
// provably unambiguous (GridOrderOptions::allow_partial); otherwise a status that says what
// was found ("found 37 of 40 dots").
// Canonical point order and object points: docs/conventions.md.

#include <circlecal/dots.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/image.hpp>
#include <circlecal/locate.hpp>

#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace circlecal {

enum class GridStatus {
  found,
  partial,         // some dots missing, the index of every found one unambiguous (allow_partial)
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
  // Accept a grid with dots missing (too small to be found at the periphery of a wide lens,
  // occluded) when the index of every found dot is provably unambiguous: the found dots are
  // one consistent lattice component, every row and every column of the pattern holds one
  // of them, there is exactly one way to place them in the pattern up to the pattern's own
  // rotational symmetry, and that symmetry is resolved by the complete grid's rule (method:
  // lib/src/grid/order.cpp). false: only complete grids are accepted.
  bool allow_partial = true;
  bool IsValid(std::string* error) const;
};

struct GridOrderResult {
  GridStatus status = GridStatus::no_dots;
  std::string message;          // what was found, for a person
  // Canonical point order -> index into the candidates; cols*rows entries when found or
  // partial, -1 for a point not found (partial only).
  std::vector<int> dot_index;
  int lattice_dots = 0;         // dots in the largest consistent lattice component
  bool found() const { return status == GridStatus::found; }
  bool usable() const { return status == GridStatus::found || status == GridStatus::partial; }
};

// Orders candidate dots into the grid (kind, cols, rows of `grid`; spacing and radius unused).
GridOrderResult order_grid(const std::vector<DotCandidate>& dots, const GridPattern& grid,
                           const GridOrderOptions& options = {});

inline constexpr double kGridMinRadiusPx = 1.5;

struct GridDetectOptions {
  // Candidates down to 1.5 px radius, the locators' smallest (find_dot_candidates alone
  // stops at 3 px): at the periphery of a wide lens a grid's dots shrink to 3 px across, and
  // the ordering rejects the specks that come with them.
  DotCandidateOptions candidates = [] {
    DotCandidateOptions o;
    o.min_radius_px = kGridMinRadiusPx;
    return o;
  }();
  GridOrderOptions order;
  bool IsValid(std::string* error) const;
};

// The sub-pixel locators detect_grid applies to the ordered dots, built once by the caller
// and shared by every image and thread (Locator::locate is const and keeps no state between
// calls). `fallback` is used for a dot where `locator` fails (a safety net, e.g. for a fit
// that does not converge); null: none, the grid is then locate_failed. The number of dots it
// located is GridObservation::fallback_dots.
struct GridLocators {
  std::unique_ptr<Locator> locator;
  std::unique_ptr<Locator> fallback;
};

// The fallback make_grid_locators uses unless told otherwise.
inline constexpr const char* kDefaultFallbackLocator = "ellipse_moment";

// Builds the locators by name (registry names; `name` empty: default_locator_name();
// `fallback` empty or equal to the main name: none). An unknown name: locator or fallback is
// null and *error names it.
GridLocators make_grid_locators(std::string_view name, std::string_view fallback = kDefaultFallbackLocator,
                                const LocatorOptions& options = {}, std::string* error = nullptr);

// Wall time of each stage of one image's detection, seconds. read_s is filled in by
// detect_grids_in_files (batch.hpp), 0 for detect_grid on pixels in memory.
struct GridTimings {
  double read_s = 0.0;        // reading and decoding the file
  double candidates_s = 0.0;  // the candidate search: the image's part and the kept polarity's
  double polarity_s = 0.0;    // Polarity::automatic: search and ordering of the other polarity, tried
                              // and not kept (light dots: the dark attempt)
  double order_s = 0.0;       // order_grid on the kept polarity's candidates
  double locate_s = 0.0;      // the sub-pixel locators on every ordered dot
};

struct GridObservation {
  GridStatus status = GridStatus::no_dots;
  std::string message;
  // Canonical order, cols*rows entries when ordered (found, partial, locate_failed); a point
  // not found (partial) is NaN, with present false.
  std::vector<Eigen::Vector2d> points_px;
  std::vector<bool> present;               // per point: found in the image; same size as points_px
  std::vector<LocateResult> located;       // per point, canonical order (default for a missing point)
  std::vector<DotCandidate> dots;          // the candidate behind each point; all candidates when not ordered
  int candidates = 0;                      // candidate dots in the image
  int lattice_dots = 0;
  int fallback_dots = 0;                   // dots located by the fallback locator
  GridTimings timings;
  bool found() const { return status == GridStatus::found; }
  bool usable() const { return status == GridStatus::found || status == GridStatus::partial; }
  int num_present() const;                 // points found (all of them when found)
};

GridObservation detect_grid(const GrayImage& image, const GridPattern& grid, const GridDetectOptions& options,
                            const Locator& locator, const Locator* fallback);

// For a single image: the default locators (make_grid_locators("")), built for this call.
// For many images build them once and call the overload above.
GridObservation detect_grid(const GrayImage& image, const GridPattern& grid, const GridDetectOptions& options);

}  // namespace circlecal

#pragma once
// Run configuration files (YAML): what to calibrate, with what, and where to write it.
//
// Paths in the file are relative to the file's own directory; RunConfig holds them
// absolute and normalised. Every mistake (syntax, unknown or duplicated key, wrong type,
// missing key, impossible value) is a circlecal::Error whose message reads
//   FILE:LINE:COL: KEY.PATH: what was expected, got what
// with 1-based line and column. `grid` is ours ({kind, cols, rows, spacing_m, radius_m})
// or a BoofCV/Kalibr target file ({from: FILE, unit_m | spacing_m | radius_m}; see
// target_formats.hpp and docs/conventions.md). Image globs are kept as patterns; expand_image_globs()
// expands them.

#include <circlecal/calibrate.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/image.hpp>

#include <string>
#include <vector>

namespace circlecal {

struct RunConfig {
  std::string source;                 // the config path as given (for messages)
  std::string config_dir;             // absolute directory the relative paths resolve against
  std::vector<std::string> images;    // absolute glob patterns or files, in file order
  GridSpec grid;
  std::string grid_file;              // absolute; the target file of `grid: {from: FILE}`, else empty
  Polarity polarity = Polarity::automatic;
  std::vector<std::string> locators;  // registered names; one unless the file compares several
  CalibrationOptions calibration;     // model, fixed parameters, loss, outlier rejection
  std::string output_dir;             // absolute
  std::string truth_path;             // absolute; empty when the file names none
  int threads = 0;                    // 0: hardware concurrency
  bool allow_truncated = false;       // images: ImageReadOptions::allow_truncated
  bool partial = true;                // detection.partial: use views with dots missing (GridOrderOptions::allow_partial)
  double uncertainty_range_m = 0.0;   // range of the projection uncertainty; 0: at infinity
};

// Reads and validates the config file at `path`. Throws circlecal::Error.
RunConfig load_config(const std::string& path);

// Parses YAML text as if read from `path_for_messages` (which also fixes the directory
// relative paths resolve against). Throws circlecal::Error.
RunConfig parse_config(const std::string& yaml_text, const std::string& path_for_messages);

// Expands config.images with glob(3): all matches, sorted, duplicates removed. Throws
// circlecal::Error naming the pattern and the config file when a pattern matches nothing.
std::vector<std::string> expand_image_globs(const RunConfig& config);

}  // namespace circlecal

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
//
// A rig (docs/rigs.md) lists `cameras:` instead of the top-level `images` and `camera`:
//   cameras:
//     - {name: left, images: "left/*.png", camera: {model: opencv5, fix: [k3]}, polarity: dark}
//     - {name: right, images: "right/*.png", camera: {model: opencv5}}
//   pair_by: order   # or stem
// Everything else (grid, output, loss, ...) is shared; `max_iterations` is the joint solve's.

#include <circlecal/calibrate.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/image.hpp>

#include <string>
#include <vector>

namespace circlecal {

// How the images of a rig's cameras pair into instants (docs/rigs.md).
//  order: the i-th image (sorted) of every camera is instant i; the counts must agree.
//  stem:  by file name: the stem with the camera's name removed (rig_stem_key()); an
//         instant some camera has no image for is one it did not see.
enum class RigPairing { order, stem };

// One camera of a rig config.
struct RigCameraConfig {
  std::string name;                 // unique; letters, digits, '_', '-', '.' (used in file names)
  std::vector<std::string> images;  // absolute glob patterns or files, as RunConfig::images
  Polarity polarity = Polarity::automatic;  // its `polarity`, else the top level's
  // Its lens: model, fixed_params, fix_* from its `camera:`; the rest is the top level's
  // (RunConfig::calibration) as parsed. The rig pipeline takes only the lens from here,
  // with_lens(RunConfig::calibration, this), so a later change to the top level holds.
  CalibrationOptions calibration;
  std::string images_at;            // "FILE:LINE:COL" of its images, for messages
};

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
  // A rig: two or more cameras (then `images` is empty and `calibration` holds the shared
  // solve settings, its max_iterations the top-level `max_iterations`).
  std::vector<RigCameraConfig> cameras;
  RigPairing pair_by = RigPairing::order;
  bool is_rig() const { return !cameras.empty(); }
};

// Reads and validates the config file at `path`. Throws circlecal::Error.
RunConfig load_config(const std::string& path);

// Parses YAML text as if read from `path_for_messages` (which also fixes the directory
// relative paths resolve against). Throws circlecal::Error.
RunConfig parse_config(const std::string& yaml_text, const std::string& path_for_messages);

// Expands config.images with glob(3): all matches, sorted, duplicates removed. Throws
// circlecal::Error naming the pattern and the config file when a pattern matches nothing,
// and for a rig's config (its images are per camera: pair_rig_images()).
std::vector<std::string> expand_image_globs(const RunConfig& config);

// A rig's images by instant: paths[camera][instant] is that camera's image of the instant,
// or "" when it has none (pair_by: stem only). instants[i] names instant i: its stem key
// (pair_by: stem, instants sorted by key) or its index (pair_by: order).
struct RigImages {
  std::vector<std::string> instants;
  std::vector<std::vector<std::string>> paths;
};

// Expands every camera's globs (as expand_image_globs) and pairs them by config.pair_by.
// Throws circlecal::Error naming the config, the line of the camera's images and the key
// (cameras[i].images) when a pattern matches nothing, when the counts differ under
// pair_by: order, or when two images of one camera have the same stem key.
RigImages pair_rig_images(const RunConfig& config);

// A rig camera's name as a config accepts it: 1 to 64 letters, digits, '_', '-', '.', not
// starting with '.' (it names output files).
bool is_usable_camera_name(const std::string& name);

// The pairing key of an image under pair_by: stem: the file name without its extension
// (the last '.' on), with the first occurrence of `camera_name` removed together with one
// separator ('_', '-', '.' or ' ') right after it or, if none follows, right before it.
// "left_0007.png" -> "0007", "0007-left.png" -> "0007", "img_left_07.png" -> "img_07",
// "left/0007.png" -> "0007" (a name not in the stem leaves it as it is). Case-sensitive.
std::string rig_stem_key(const std::string& path, const std::string& camera_name);

}  // namespace circlecal

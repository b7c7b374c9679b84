#pragma once
// Target descriptions of other calibration tools, read as our GridSpec.
//
//  - BoofCV's calibration_target.yaml (a serialised ConfigCalibrationTarget) of type
//    CIRCLE_GRID or CIRCLE_HEXAGONAL: grid.numRows, grid.numCols, grid.shapeDistance (centre
//    distance) and grid.shapeSize (dot diameter) in the file's own, arbitrary unit (older
//    files: centerDistance, circleDiameter).
//  - Kalibr's target YAML with target_type 'circlegrid': targetRows, targetCols,
//    spacingMeters and asymmetricGrid; it gives no dot size.
//
// How their rows and columns map onto our kinds, COLSxROWS and canonical order:
// docs/conventions.md ("Target files of other tools"). Errors throw circlecal::Error naming
// the file, the line and the key.

#include <circlecal/grid.hpp>

#include <optional>
#include <string>
#include <string_view>

namespace circlecal {

enum class TargetFormat { boofcv, kalibr };

struct TargetFile {
  TargetFormat format = TargetFormat::boofcv;
  // kind, cols and rows in our terms. BoofCV: spacing_m and radius_m hold the file's
  // centre distance and dot radius in the file's unit (not metres). Kalibr: spacing_m in
  // metres, radius_m = 0 (the file has no dot size).
  GridSpec grid;
  bool metric = false;   // spacing_m is in metres (Kalibr)
  std::string summary;   // the target as the tool writes it, e.g. "BoofCV CIRCLE_HEXAGONAL numRows 24 numCols 28"
};

// Reads a BoofCV or Kalibr target file (recognised by its keys). Throws circlecal::Error.
TargetFile read_target_file(const std::string& path);
// The same on the file's text; `path_for_messages` names it in errors.
TargetFile parse_target_file(const std::string& yaml_text, const std::string& path_for_messages);

// Our "KIND:COLSxROWS" (parse_grid_size), or BoofCV's dimensions as BoofCV writes them:
// "boofcv-grid:ROWSxCOLS" (CIRCLE_GRID numRows x numCols) and "boofcv-hexagonal:ROWSxCOLS"
// (CIRCLE_HEXAGONAL numRows x numCols, e.g. boofcv-hexagonal:24x28 = hexagonal:12x28).
// Spacing and radius stay zero.
std::optional<GridPattern> parse_grid_notation(std::string_view text, std::string* error);

// BoofCV's CIRCLE_HEXAGONAL numRows x numCols as our hexagonal grid (cols = numRows/2,
// rows = numCols); nullopt with `*error` set when numRows is odd (its columns then
// alternate in length, which our hexagonal grid cannot hold) or a size is below 2.
std::optional<GridSpec> boofcv_hexagonal_grid(int num_rows, int num_cols, std::string* error);

}  // namespace circlecal

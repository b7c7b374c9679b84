#pragma once
// Detection outputs as text, shared by `calib_circles detect` (stdout) and `calibrate`
// (detections.vnl; written with write_file_atomically, circlecal/atomic_file.hpp).

#include <circlecal/batch.hpp>
#include <circlecal/grid.hpp>

#include <string>
#include <vector>

namespace circlecal {

enum class DetectionsFormat {
  circlecal,  // "# image row col x y", then one row per found grid point; "IMAGE - - - -" if not found
  mrcal,      // mrcal's corners cache: "# filename x y level", every grid point, "filename -1 -1 -"
              // for one a partial grid did not find (level '-': ignored); "filename - - -" if not found
};

// Images that could not be read are left out (they are errors, reported by the caller).
std::string format_detections(const std::vector<ImageDetection>& detections, const GridPattern& grid,
                              DetectionsFormat format);

// The same in parts, for writing while a batch runs: the header line, then each image's rows.
std::string format_detections_header(DetectionsFormat format);
std::string format_detection_rows(const ImageDetection& detection, const GridPattern& grid, DetectionsFormat format);

}  // namespace circlecal

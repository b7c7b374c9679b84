#include <circlecal/detections_io.hpp>

#include <cstdio>

namespace circlecal {

std::string format_detections_header(DetectionsFormat format) {
  return format == DetectionsFormat::mrcal ? "# filename x y level\n" : "# image row col x y\n";
}

std::string format_detection_rows(const ImageDetection& d, const GridPattern& grid, DetectionsFormat format) {
  const bool mrcal = format == DetectionsFormat::mrcal;
  if (!d.read_ok) return "";
  if (!d.observation.usable()) return d.path + (mrcal ? " - - -\n" : " - - - -\n");
  std::string out;
  char line[64];
  for (int k = 0; k < grid.num_points(); ++k) {
    const Eigen::Vector2d& p = d.observation.points_px[static_cast<std::size_t>(k)];
    // A point a partial grid did not find: mrcal's corners cache keeps every corner of the
    // board, with level '-' (ignored by mrcal); the circlecal format lists found points only.
    if (!d.observation.present[static_cast<std::size_t>(k)]) {
      if (mrcal) out += d.path + " -1 -1 -\n";
      continue;
    }
    if (mrcal)
      std::snprintf(line, sizeof line, " %.6f %.6f 0\n", p.x(), p.y());
    else
      std::snprintf(line, sizeof line, " %d %d %.6f %.6f\n", k / grid.cols, k % grid.cols, p.x(), p.y());
    out += d.path + line;
  }
  return out;
}

std::string format_detections(const std::vector<ImageDetection>& detections, const GridPattern& grid,
                              DetectionsFormat format) {
  std::string out = format_detections_header(format);
  for (const ImageDetection& d : detections) out += format_detection_rows(d, grid, format);
  return out;
}

}  // namespace circlecal

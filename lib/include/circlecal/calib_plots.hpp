#pragma once
// Calibration plots as PNG files (OpenCV drawing), each written atomically; every failure
// throws circlecal::Error naming the file.
//
// Plots over the image frame (vectors, residuals, bias, coverage) are drawn on a white
// canvas of the image's size, scaled down by s = min(1, max_side_px / max(width, height))
// (plot_frame_size()); a point at pixel (x, y) is drawn at (s x, s y). Text in the top
// left corner says what is shown and gives the scale.

#include <circlecal/calibrate.hpp>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace circlecal {

struct PlotOptions {
  int max_side_px = 1600;   // longest side of an image-frame plot
  // Vector plots: drawn arrow length / vector length. 0: automatic, so that the 95th
  // percentile vector is 4% of the canvas's longer side.
  double arrow_scale = 0.0;
  int coverage_cell_px = 0;  // coverage map cell side in image px; 0: 1/16 of the longer side
  bool IsValid(std::string* error) const;
};

struct PlotSize {
  int width = 0, height = 0;
};
PlotSize plot_frame_size(int image_width, int image_height, const PlotOptions& options = {});

// One arrow per point, from points_px[i] along vectors_px[i] * scale, with a scale bar,
// `title` and the RMS and maximum vector length in the corner. Each point is marked with a
// small dot, also where its vector is zero.
void plot_vectors(const std::string& path, int image_width, int image_height,
                  const std::vector<Eigen::Vector2d>& points_px, const std::vector<Eigen::Vector2d>& vectors_px,
                  const std::string& title, const PlotOptions& options = {});

// The residual (projected - observed) of every inlier point of the used views, from the
// observed point. `views` are the observations `result` was calibrated from.
void plot_residuals(const std::string& path, const std::vector<ViewObservation>& views,
                    const CalibrationResult& result, const PlotOptions& options = {});

// The bias model's predicted centre shift (CalibrationResult::bias_px) at every point of
// the used views. When bias_px is empty or all zero, the plot shows the points and says so.
void plot_bias(const std::string& path, const std::vector<ViewObservation>& views, const CalibrationResult& result,
               const PlotOptions& options = {});
// True when result.bias_px holds a non-zero vector.
bool has_bias(const CalibrationResult& result);

// One bar per view, its height the view's RMS reprojection error, labelled below with
// labels[i] (e.g. the view index); a dashed line at the overall RMS `overall_rms_px`
// (none if <= 0). Canvas width x height.
void plot_view_rms(const std::string& path, const std::vector<double>& view_rms_px,
                   const std::vector<std::string>& labels, double overall_rms_px, int width = 900,
                   int height = 420);

// Every observed point over the image frame, on cells shaded by how many points fall into
// them (darker = more; empty cells white), with the number of empty cells.
void plot_coverage(const std::string& path, int image_width, int image_height,
                   const std::vector<ViewObservation>& views, const PlotOptions& options = {});

// A heat map of a value sampled on a regular grid of pixels (samples_px[i] = (i*step,
// j*step), values[i] in px; NaN = not available, drawn grey): each sample fills the step x
// step cell around it, from white (0) through yellow to dark red (the largest value, or
// `max_value` when > 0), with `title`, the colour scale and the RMS / maximum in the corner.
// `outline_px` (optional) is drawn as a closed polygon, e.g. the observed region's hull.
// Used for uncertainty.png (calibrate) and the projection difference of `diff`/`crossval`.
void plot_heat_map(const std::string& path, int image_width, int image_height,
                   const std::vector<Eigen::Vector2d>& samples_px, const std::vector<double>& values, double step_px,
                   const std::string& title, const std::vector<Eigen::Vector2d>& outline_px = {},
                   double max_value = 0.0, const PlotOptions& options = {});

}  // namespace circlecal

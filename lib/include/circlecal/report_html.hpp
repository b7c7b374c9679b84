#pragma once
// A self-contained report.html: one file that opens offline, every image inline as a
// base64 data: URI (the PNGs the run already wrote), no script or style from elsewhere.
// It shows the parameters with their sigma, the projection uncertainty, the images that
// were rejected and why, the per-view RMS, the residual distribution (inline SVG
// histogram), per-view residual vectors (inline SVG), the plots (residual vectors, coverage, uncertainty, bias, cross-validation
// when given) and the outlier points. A small inline script marks <body data-images-ok>
// with how many images decoded (naturalWidth > 0) out of how many (tests read it back).

#include <circlecal/calib_io.hpp>
#include <circlecal/calibrate.hpp>

#include <string>
#include <utility>
#include <vector>

namespace circlecal {

struct HtmlReportInput {
  std::string title = "circlecal calibration report";
  const CalibrationResult* result = nullptr;
  ReportExtras extras;  // image paths, rejected images, locator, bias, uncertainty figures
  // The observed points per input view (as given to calibrate), for the per-view residual
  // vectors (inline SVG, one small frame per used view); empty: none drawn.
  std::vector<ViewObservation> views;
  // Cross-validation (`calibrate --crossval`): the halves' difference and its prediction.
  bool has_crossval = false;
  double crossval_diff_rms_px = 0.0, crossval_predicted_rms_px = 0.0;
  // (caption, PNG file to inline), in display order; a missing file is an error.
  std::vector<std::pair<std::string, std::string>> plots;
};

// The HTML text. Throws circlecal::Error naming a plot file that cannot be read.
std::string render_report_html(const HtmlReportInput& input);

// render_report_html, written atomically to `path`.
void write_report_html(const std::string& path, const HtmlReportInput& input);

// RFC 4648 base64 (with padding).
std::string base64_encode(const std::string& bytes);

}  // namespace circlecal

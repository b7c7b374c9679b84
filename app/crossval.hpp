#pragma once
// Cross-validation of one detection run (crossval_command.cpp): two disjoint halves of the
// views calibrated on their own and compared (`calib_circles crossval`, `calibrate --crossval`).

#include "pipeline.hpp"

#include <circlecal/config.hpp>
#include <circlecal/projection_diff.hpp>

#include <vector>

namespace circlecal::app {

struct SplitResult {
  std::vector<int> a, b;  // view indices into the detection run
  CalibrationRun run_a, run_b;
  ProjectionDiffResult diff;        // A vs B, implied rotation fitted, over both halves' observed region
  double predicted_rms_px = 0.0;    // sqrt(mean(sigma_A^2 + sigma_B^2)) over the same samples
  int predicted_samples = 0;
};

// Calibrates views `a` and `b` of `det` with the config's options and compares them.
// Throws circlecal::Error when a half fails to calibrate.
SplitResult run_split(const DetectionRun& det, const RunConfig& cfg, std::vector<int> a, std::vector<int> b);

// The interleaved split (even / odd views). Throws circlecal::Error below 6 views.
SplitResult interleaved_split(const DetectionRun& det, const RunConfig& cfg);

}  // namespace circlecal::app

#pragma once
// The rig's pipeline (docs/rigs.md), for `calibrate` with a config that lists `cameras`:
// every camera's images detected with its own polarity (detect_image_files), paired into
// instants (pair_rig_images), one joint calibrate_rig (which also gives a symmetric
// board one numbering in every camera), the comparison with a rendered
// rig's truth, and the outputs as one all-or-nothing set.

#include "pipeline.hpp"

#include <circlecal/config.hpp>
#include <circlecal/rig.hpp>
#include <circlecal/rig_io.hpp>

#include <string>
#include <vector>

namespace circlecal::app {

struct RigRun {
  RigImages images;  // paths[camera][instant]
  // Per camera, as a single-camera run: its detection with one view per instant (empty
  // where it has no image or no grid; used_paths[instant] "" where it has no image), its
  // part of the joint result and, with a truth, its figures against its true camera.
  std::vector<CalibrationRun> cameras;
  RigResult result;
  double detect_s = 0.0, solve_s = 0.0;
  bool has_truth = false;
  std::string truth_path;
  std::vector<RigCameraTruthFigures> truth;  // per camera
};

// Throws circlecal::Error (a bad config, an unreadable image, a camera without any view of
// the grid, a failed calibration with its status and message, a truth that does not fit),
// Interrupted on SIGINT.
RigRun run_rig_calibration(const RunConfig& cfg);

// Writes, all or none, into out_dir: per camera camera-NAME.yaml, camera-NAME.cameramodel
// (not for fisheye4), camera-NAME-{camera_info.yaml, report.json, detections.vnl, *.png,
// report.html}; stereo.yaml for two cameras; the rig's report.json. Returns the files.
std::vector<std::string> write_rig_outputs(const RigRun& run, const GridSpec& grid, const std::string& out_dir,
                                           const std::string& out_what);

}  // namespace circlecal::app

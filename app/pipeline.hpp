#pragma once
// The calibration pipeline shared by `calibrate` and `compare`: detection over the
// config's images, the calibration, the comparison with the renderer's truth, and the
// outputs, which appear all together or not at all.

#include <circlecal/atomic_file.hpp>
#include <circlecal/batch.hpp>
#include <circlecal/calib_io.hpp>
#include <circlecal/calibrate.hpp>
#include <circlecal/config.hpp>
#include <circlecal/projection_diff.hpp>
#include <circlecal/truth.hpp>

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace circlecal::app {

// Wall-clock seconds since t0 (the runs' timings).
inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Detection with one locator over every image the config lists.
struct DetectionRun {
  std::string locator;                      // resolved name (never empty)
  std::vector<ImageDetection> detections;   // every listed image, in order
  std::vector<ViewObservation> views;       // the images showing the grid (complete, or partial: ViewObservation::present)
  std::vector<std::string> used_paths;      // per view
  std::vector<RejectedImage> rejected;      // the other images, with the reason
  int width = 0, height = 0;
  double detect_s = 0.0;
};

// Throws circlecal::Error when `cfg` is a rig's (config.hpp: cameras): the commands other
// than `calibrate` take one camera.
void require_one_camera(const RunConfig& cfg);

// Throws circlecal::Error when an image cannot be read (naming it and the config), when
// images differ in size, or when no image shows the complete grid (listing why for each);
// Interrupted on SIGINT. An empty `locator` means the config's first, or the default.
DetectionRun detect_views(const RunConfig& cfg, const std::string& locator);

// The same over `images` (already expanded) with `polarity`; `listed_by` names where they
// come from in messages (the config, or a rig's camera in it).
DetectionRun detect_image_files(const RunConfig& cfg, const std::vector<std::string>& images, Polarity polarity,
                                const std::string& locator, const std::string& listed_by);

struct CalibrationRun {
  DetectionRun detection;
  CalibrationOptions options;
  CalibrationResult result;
  double solve_s = 0.0;
  bool has_truth = false;
  TruthFigures truth;  // when has_truth
  double uncertainty_range_m = 0.0;  // the config's uncertainty_range_m (0: at infinity)
  // With `calibrate --crossval` (crossval.hpp): the interleaved halves' difference map,
  // written as crossval.png and shown in report.html.
  bool has_crossval = false;
  std::vector<Eigen::Vector2d> crossval_samples_px;
  std::vector<double> crossval_diff_px;
  double crossval_diff_rms_px = 0.0, crossval_predicted_rms_px = 0.0;
};

// Calibrates the detected views with `options`. Throws circlecal::Error when the
// calibration fails (with its status and message), Interrupted on SIGINT. With `truth`,
// fills in the figures against it.
CalibrationRun calibrate_views(const DetectionRun& detection, const GridSpec& grid, const CalibrationOptions& options,
                               const RenderTruth* truth, const std::string& truth_path);

// detect_views + calibrate_views with the config's options and truth (if any).
CalibrationRun run_calibration(const RunConfig& cfg, const std::string& locator);

// Every observed point of the views the calibration used: the region over which cameras
// are compared (projection_diff.hpp).
std::vector<Eigen::Vector2d> observed_region(const CalibrationRun& run);

// The figures against the truth: parameter errors (same model only), the projection
// difference from the true camera over the observed region, and the located centres
// against the true ones, matching images to the truth's views by file name.
TruthFigures compare_with_truth(const CalibrationRun& run, const RenderTruth& truth, const std::string& truth_path);

// A set of output files that appear together or not at all. Files are written to staged
// names in their directory (stage()), and commit() renames them into place with SIGINT
// blocked. Destroyed without a commit (an error, an interrupt), it removes the staged
// files and the directories it created, so a previous result stays as it was.
class OutputSet {
 public:
  OutputSet() = default;
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  // Creates `dir` (and its parents) if needed. Throws circlecal::Error naming it and `what`
  // (e.g. "the config's 'output'").
  void make_directory(const std::string& dir, const std::string& what);
  // The staged path to write `target` to.
  std::string stage(const std::string& target);
  // stage(target), then writer(staged path); a writer's Error is rethrown naming `target`.
  // Returns the staged path.
  std::string write(const std::string& target, const std::function<void(const std::string&)>& writer);
  // Throws Interrupted (nothing renamed) if SIGINT arrived before the renames began.
  void commit();
  const std::vector<std::string>& targets() const { return targets_; }

 private:
  std::vector<StagedFile> staged_;
  std::vector<std::string> targets_;
  std::vector<std::string> created_dirs_;  // outermost first
  bool committed_ = false;
};

// The projection uncertainty of `run` at run.uncertainty_range_m over its observed region
// and over the whole image (projection_diff.hpp); empty figures (count 0) without covariance.
UncertaintySummary uncertainty_of(const CalibrationRun& run);

// The names of one camera's outputs. A lone camera: camera.yaml, camera.cameramodel,
// report.json, ...; a rig's camera NAME (rig_pipeline.hpp): camera-NAME.yaml,
// camera-NAME.cameramodel (with its rt_cam_ref), and camera-NAME- before every other name
// (camera-NAME-report.json, camera-NAME-residuals.png, ...).
struct OutputLayout {
  std::string name = "camera";  // also camera_info.yaml's camera_name
  bool rig = false;
  Pose rt_cam_ref;              // the .cameramodel's extrinsics (identity for a lone camera)
  std::string file_name(const std::string& base) const;
};

// Stages every output of `run` in `out_dir`, named by `layout`: camera.yaml, camera_info.yaml (ROS),
// camera.cameramodel (not for
// fisheye4), report.json, detections.vnl, residuals.png, view_rms.png, coverage.png,
// bias.png, uncertainty.png (when the covariance is there), report.html (report_html.hpp:
// everything above inline).
void stage_outputs(OutputSet* set, const CalibrationRun& run, const GridSpec& grid, const std::string& out_dir,
                   const std::string& out_what, const OutputLayout& layout);

// stage_outputs + commit. Returns the files written.
std::vector<std::string> write_outputs(const CalibrationRun& run, const GridSpec& grid, const std::string& out_dir,
                                       const std::string& out_what);

const char* bias_name(BiasCorrection bias);

}  // namespace circlecal::app

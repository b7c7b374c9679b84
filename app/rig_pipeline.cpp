#include "rig_pipeline.hpp"

#include "interrupt.hpp"

#include <circlecal/error.hpp>
#include <circlecal/truth.hpp>

#include <Eigen/Geometry>

#include <chrono>
#include <filesystem>
#include <map>
#include <optional>

namespace circlecal::app {
namespace fs = std::filesystem;

namespace {

// The detection of one camera's images, one view per instant.
DetectionRun detect_camera(const RunConfig& cfg, std::size_t c, const std::vector<std::string>& paths) {
  const RigCameraConfig& cam = cfg.cameras[c];
  std::vector<std::string> files;
  for (const std::string& p : paths)
    if (!p.empty()) files.push_back(p);
  DetectionRun det = detect_image_files(cfg, files, cam.polarity, std::string(),
                                        "camera '" + cam.name + "' (cameras[" + std::to_string(c) + "]) of " + cfg.source);
  std::map<std::string, ViewObservation> view_of;
  for (std::size_t v = 0; v < det.views.size(); ++v) view_of[det.used_paths[v]] = det.views[v];
  det.views.clear();
  det.used_paths.clear();
  for (const std::string& p : paths) {
    const auto it = view_of.find(p);
    det.views.push_back(it != view_of.end() ? it->second : ViewObservation{});
    det.used_paths.push_back(p);
  }
  return det;
}

RigCameraTruthFigures truth_figures(const RigCameraResult& est, const RigCameraTruth& truth) {
  RigCameraTruthFigures f;
  const Eigen::Matrix3d dR =
      rotation_matrix(est.cam_from_ref.rotation_rad) * rotation_matrix(truth.cam_from_ref.rotation_rad).transpose();
  f.rotation_error_rad = Eigen::AngleAxisd(dR).angle();
  f.translation_error_m = (est.cam_from_ref.translation_m - truth.cam_from_ref.translation_m).norm();
  f.baseline_m = rig_baseline_m(est.cam_from_ref);
  f.true_baseline_m = rig_baseline_m(truth.cam_from_ref);
  return f;
}

}  // namespace

RigRun run_rig_calibration(const RunConfig& cfg) {
  std::optional<RigTruth> truth;
  if (!cfg.truth_path.empty()) truth = read_rig_truth(cfg.truth_path);  // fail before the long part
  std::vector<const RigCameraTruth*> truth_of(cfg.cameras.size(), nullptr);
  if (truth) {
    for (std::size_t c = 0; c < cfg.cameras.size(); ++c) {
      for (const RigCameraTruth& t : truth->cameras)
        if (t.name == cfg.cameras[c].name) truth_of[c] = &t;
      if (!truth_of[c])
        throw Error(cfg.source + ": truth: the rig truth '" + cfg.truth_path + "' has no camera named '" +
                    cfg.cameras[c].name + "'");
    }
  }
  RigRun run;
  run.images = pair_rig_images(cfg);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<RigCameraInput> inputs;
  for (std::size_t c = 0; c < cfg.cameras.size(); ++c) {
    CalibrationRun cam;
    cam.detection = detect_camera(cfg, c, run.images.paths[c]);
    // The lens is the camera's, the rest the top level's (so an override there, e.g.
    // calibrate --bias, holds for every camera).
    cam.options = with_lens(cfg.calibration, cfg.cameras[c].calibration);
    cam.uncertainty_range_m = cfg.uncertainty_range_m;
    RigCameraInput in;
    in.name = cfg.cameras[c].name;
    in.width = cam.detection.width;
    in.height = cam.detection.height;
    in.options = cam.options;
    in.views = cam.detection.views;
    inputs.push_back(std::move(in));
    run.cameras.push_back(std::move(cam));
  }
  run.detect_s = seconds_since(t0);

  RigOptions options;
  options.solve = cfg.calibration;
  const auto t1 = std::chrono::steady_clock::now();
  run.result = calibrate_rig(inputs, cfg.grid, options);
  run.solve_s = seconds_since(t1);
  throw_if_interrupted();
  if (!run.result.ok())
    throw Error("rig calibration failed (" + std::to_string(cfg.cameras.size()) + " cameras, " +
                std::to_string(run.images.instants.size()) + " instants, locator " + run.cameras[0].detection.locator +
                ", bias " + bias_name(cfg.calibration.bias) + "): " + to_string(run.result.status) + ": " +
                run.result.message);
  if (run.result.cameras.size() != run.cameras.size())
    throw Error("rig calibration returned " + std::to_string(run.result.cameras.size()) + " cameras for " +
                std::to_string(run.cameras.size()));
  for (std::size_t c = 0; c < run.cameras.size(); ++c) {
    CalibrationRun& cam = run.cameras[c];
    // The views as solved: a symmetric board's renumbered to camera 0's numbering.
    cam.detection.views = run.result.cameras[c].views;
    cam.result = run.result.cameras[c].calibration;
    cam.solve_s = run.solve_s;
    if (truth_of[c]) {
      cam.truth = compare_with_truth(cam, truth_of[c]->truth, cfg.truth_path);
      cam.has_truth = true;
      run.truth.push_back(truth_figures(run.result.cameras[c], *truth_of[c]));
    }
  }
  run.has_truth = static_cast<bool>(truth);
  run.truth_path = cfg.truth_path;
  return run;
}

std::vector<std::string> write_rig_outputs(const RigRun& run, const GridSpec& grid, const std::string& out_dir,
                                           const std::string& out_what) {
  OutputSet set;
  RigReportExtras extras;
  extras.locator = run.cameras.empty() ? "" : run.cameras[0].detection.locator;
  extras.bias = run.cameras.empty() ? "" : bias_name(run.cameras[0].options.bias);
  extras.timings_s = {{"detect", run.detect_s}, {"solve", run.solve_s}};
  extras.instants = run.images.instants;
  extras.image_paths = run.images.paths;
  extras.has_truth = run.has_truth;
  extras.truth_path = run.truth_path;
  extras.truth = run.truth;
  for (std::size_t c = 0; c < run.cameras.size(); ++c) {
    OutputLayout layout;
    layout.name = run.result.cameras[c].name;
    layout.rig = true;
    layout.rt_cam_ref = run.result.cameras[c].cam_from_ref;
    const std::size_t before = set.targets().size();
    stage_outputs(&set, run.cameras[c], grid, out_dir, out_what, layout);
    std::vector<std::string> files;
    for (std::size_t i = before; i < set.targets().size(); ++i)
      files.push_back(fs::path(set.targets()[i]).filename().string());
    extras.files.push_back(files);
  }
  const fs::path out(out_dir);
  if (run.result.cameras.size() == 2)
    set.write((out / "stereo.yaml").string(), [&](const std::string& p) { write_stereo_yaml(p, run.result); });
  if (kalibr_camchain_supported(run.result, nullptr))
    set.write((out / "camchain.yaml").string(), [&](const std::string& p) { write_kalibr_camchain(p, run.result); });
  set.write((out / "report.json").string(), [&](const std::string& p) { write_rig_report_json(p, run.result, extras); });
  set.commit();
  return set.targets();
}

}  // namespace circlecal::app

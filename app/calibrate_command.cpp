// calib_circles calibrate --config FILE.yaml [--out DIR]: detection over the config's
// images, then the Ceres calibration; writes camera.yaml, camera.cameramodel, report.json
// and detections.vnl into the output directory (each file atomically) and prints a summary.
#include "commands.hpp"

#include <circlecal/atomic_file.hpp>
#include <circlecal/batch.hpp>
#include <circlecal/calib_io.hpp>
#include <circlecal/calibrate.hpp>
#include <circlecal/config.hpp>
#include <circlecal/detections_io.hpp>
#include <circlecal/error.hpp>
#include <circlecal/truth.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

namespace circlecal::app {
namespace {

struct CalibrateArgs {
  std::string config;
  std::string out;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int run_calibrate(const CalibrateArgs& args) {
  const RunConfig cfg = load_config(args.config);
  const std::string out_dir = args.out.empty() ? cfg.output_dir : args.out;
  const std::vector<std::string> images = expand_image_globs(cfg);

  GridDetectOptions detect;
  detect.candidates.polarity = cfg.polarity;
  detect.locator = cfg.locators.empty() ? std::string() : cfg.locators.front();
  BatchOptions batch;
  batch.threads = cfg.threads;
  batch.progress = progress_line_on_terminal("detect");
  auto t0 = std::chrono::steady_clock::now();
  const std::vector<ImageDetection> detections = detect_grids_in_files(images, cfg.grid, detect, batch);
  const double detect_s = seconds_since(t0);
  for (const ImageDetection& d : detections)
    if (!d.read_ok) throw Error(d.error + " (listed by " + cfg.source + ")");

  std::vector<ViewObservation> views;
  std::vector<std::string> used_paths;
  int width = 0, height = 0;
  for (const ImageDetection& d : detections) {
    if (!d.observation.found()) {
      std::printf("  rejected %s: %s: %s\n", d.path.c_str(), to_string(d.observation.status),
                  d.observation.message.c_str());
      continue;
    }
    if (width == 0) {
      width = d.width;
      height = d.height;
    } else if (d.width != width || d.height != height) {
      throw Error("image '" + d.path + "' is " + std::to_string(d.width) + "x" + std::to_string(d.height) +
                  ", the others " + std::to_string(width) + "x" + std::to_string(height) +
                  ": one camera, one image size");
    }
    views.push_back({d.observation.points_px});
    used_paths.push_back(d.path);
  }
  if (views.empty()) throw Error("no image listed by " + cfg.source + " shows the complete grid");

  t0 = std::chrono::steady_clock::now();
  const CalibrationResult result = calibrate(views, cfg.grid, width, height, cfg.calibration);
  const double solve_s = seconds_since(t0);
  if (!result.ok())
    throw Error("calibration failed: " + std::string(to_string(result.status)) + ": " + result.message);

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw Error("cannot create output directory '" + out_dir + "': " + ec.message());
  const std::filesystem::path out(out_dir);
  ReportExtras extras;
  extras.locator = detect.locator.empty() ? default_locator_name() : detect.locator;
  extras.timings_s = {{"detect", detect_s}, {"solve", solve_s}};
  extras.image_paths = used_paths;
  write_opencv_yaml((out / "camera.yaml").string(), result);
  const bool mrcal_ok = result.intrinsics.model != CameraModel::fisheye4;
  if (mrcal_ok) write_mrcal_cameramodel((out / "camera.cameramodel").string(), result);
  write_report_json((out / "report.json").string(), result, extras);
  write_file_atomically((out / "detections.vnl").string(), format_detections(detections, cfg.grid, DetectionsFormat::circlecal));

  // Summary.
  std::printf("calibrated %s from %zu of the %zu images listed by %s (locator %s, detect %.2f s, solve %.2f s)\n",
              to_string(result.intrinsics.model), views.size(), detections.size(), args.config.c_str(),
              extras.locator.c_str(), detect_s, solve_s);
  const std::vector<std::string> names = parameter_names(result.intrinsics.model);
  for (std::size_t i = 0; i < result.intrinsics.params.size(); ++i) {
    const double sd = i < result.param_stddev.size() ? result.param_stddev[i] : 0.0;
    std::printf("  %-3s = %14.6f +- %.6f\n", i < names.size() ? names[i].c_str() : "?", result.intrinsics.params[i], sd);
  }
  std::printf("  RMS reprojection error %.4f px, %zu outlier points rejected\n", result.rms_reprojection_error_px,
              result.outliers.size());
  std::size_t worst = 0;
  for (std::size_t v = 0; v < result.view_rms_px.size(); ++v)
    if (result.view_rms_px[v] > result.view_rms_px[worst]) worst = v;
  if (!result.view_rms_px.empty())
    std::printf("  worst view %s: %.4f px\n", used_paths[worst].c_str(), result.view_rms_px[worst]);
  if (!cfg.truth_path.empty()) {
    const RenderTruth truth = read_truth(cfg.truth_path);
    if (truth.camera.model == result.intrinsics.model) {
      std::printf("  against the renderer's truth (%s):\n", cfg.truth_path.c_str());
      for (std::size_t i = 0; i < truth.camera.params.size() && i < names.size(); ++i)
        std::printf("    %-3s error %+.6f\n", names[i].c_str(), result.intrinsics.params[i] - truth.camera.params[i]);
    } else {
      std::printf("  truth camera is %s, not %s: no parameter comparison\n", to_string(truth.camera.model),
                  to_string(result.intrinsics.model));
    }
  }
  std::printf("  wrote %s/{camera.yaml,%sreport.json,detections.vnl}\n", out_dir.c_str(),
              mrcal_ok ? "camera.cameramodel," : "");
  return kExitOk;
}

}  // namespace

void add_calibrate_command(CLI::App& app, Runner* run) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* sub = app.add_subcommand("calibrate", "Calibrate a camera from the images a YAML config lists");
  sub->add_option("--config", args->config, "Run config (config/*.yaml shows every key)")->required();
  sub->add_option("--out", args->out, "Output directory (default: the config's 'output')");
  sub->callback([run, args] { *run = [args] { return run_calibrate(*args); }; });
}

}  // namespace circlecal::app

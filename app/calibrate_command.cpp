// calib_circles calibrate --config FILE.yaml [--out DIR]: detection over the config's
// images, then the Ceres calibration (pipeline.hpp); writes camera.yaml,
// camera.cameramodel, report.json, detections.vnl and the plots into the output directory,
// all of them or none, and prints a summary. A config listing `cameras` is a rig
// (rig_pipeline.hpp, docs/rigs.md).
#include "commands.hpp"
#include "crossval.hpp"
#include "interrupt.hpp"
#include "pipeline.hpp"
#include "rig_pipeline.hpp"

#include <circlecal/calib_io.hpp>
#include <circlecal/config.hpp>
#include <circlecal/error.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numeric>

namespace circlecal::app {
namespace {

struct CalibrateArgs {
  std::string config;
  std::string out;
  std::string bias;  // empty: the config's
  bool allow_truncated = false;  // or the config's
  double uncertainty_range_m = -1.0;  // < 0: the config's
  bool crossval = false;              // also the interleaved cross-validation (crossval.hpp)
};

// Each intrinsic parameter with its sigma (0 when not computed), `indent` spaces in.
void print_parameters(const CalibrationResult& result, int indent) {
  const std::vector<std::string> names = parameter_names(result.intrinsics.model);
  for (std::size_t i = 0; i < result.intrinsics.params.size(); ++i) {
    const double sd = i < result.param_stddev.size() ? result.param_stddev[i] : 0.0;
    std::printf("%*s%-3s = %14.6f +- %.6f\n", indent, "", i < names.size() ? names[i].c_str() : "?",
                result.intrinsics.params[i], sd);
  }
}

// "  wrote DIR/{a,b,...}" over the files' names.
void print_written(const std::vector<std::string>& files, const std::string& out_dir) {
  std::string list;
  for (const std::string& f : files) list += (list.empty() ? "" : ",") + std::filesystem::path(f).filename().string();
  std::printf("  wrote %s/{%s}\n", out_dir.c_str(), list.c_str());
}

void print_summary(const CalibrationRun& run, const RunConfig& cfg, const std::vector<std::string>& files,
                   const std::string& out_dir) {
  const CalibrationResult& result = run.result;
  const DetectionRun& det = run.detection;
  std::printf("calibrated %s from %zu of the %zu images listed by %s (locator %s, bias %s, detect %.2f s, solve %.2f s)\n",
              to_string(result.intrinsics.model), det.views.size(), det.detections.size(), cfg.source.c_str(),
              det.locator.c_str(), bias_name(run.options.bias), det.detect_s, run.solve_s);
  for (const RejectedImage& r : det.rejected) std::printf("  rejected %s: %s\n", r.path.c_str(), r.reason.c_str());
  print_parameters(result, 2);
  std::printf("  RMS reprojection error %.4f px, %zu outlier points rejected\n", result.rms_reprojection_error_px,
              result.outliers.size());
  if (!result.outliers.empty()) {
    std::printf("  outliers (image: points):");
    std::size_t shown = 0;
    for (std::size_t v = 0; v < det.used_paths.size(); ++v) {
      std::vector<int> ids;
      for (const PointIndex& o : result.outliers)
        if (static_cast<std::size_t>(o.view) == v) ids.push_back(o.point);
      std::sort(ids.begin(), ids.end());
      std::string pts;
      for (int id : ids) pts += (pts.empty() ? "" : " ") + std::to_string(id);
      if (pts.empty()) continue;
      if (shown++ == 4) {
        std::printf(" ... (all in report.json)");
        break;
      }
      std::printf("%s %s: %s", shown > 1 ? ";" : "", std::filesystem::path(det.used_paths[v]).filename().c_str(),
                  pts.c_str());
    }
    std::printf("\n");
  }
  if (!result.compact_covariance.empty()) {
    const UncertaintySummary u = uncertainty_of(run);
    const std::string at = u.range_m > 0.0 ? "at " + std::to_string(u.range_m) + " m" : "at infinity";
    std::printf("  projection uncertainty %s (mrcal rms-stdev, 1 sigma, observation sigma %.4f px): observed region "
                "RMS %.4f px, max %.4f px; whole image RMS %.4f px\n",
                at.c_str(), result.observation_sigma_px, u.observed.rms_px, u.observed.max_px, u.image.rms_px);
  }
  if (run.has_crossval)
    std::printf("  cross-validation (interleaved halves): difference %.4f px RMS, predicted %.4f px, ratio %.2f "
                "(mrcal: about 1; above 2 the model does not fit)\n",
                run.crossval_diff_rms_px, run.crossval_predicted_rms_px,
                run.crossval_predicted_rms_px > 0.0 ? run.crossval_diff_rms_px / run.crossval_predicted_rms_px : 0.0);
  if (result.calobject_warp_m.size() == 2) {
    const bool sd = result.calobject_warp_sigma_m.size() == 2;
    std::printf("  board warp (calobject_warp): %.3f +- %.3f mm along x, %.3f +- %.3f mm along y\n",
                1e3 * result.calobject_warp_m[0], sd ? 1e3 * result.calobject_warp_sigma_m[0] : 0.0,
                1e3 * result.calobject_warp_m[1], sd ? 1e3 * result.calobject_warp_sigma_m[1] : 0.0);
  }
  std::vector<std::size_t> order(result.view_rms_px.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return result.view_rms_px[a] > result.view_rms_px[b]; });
  if (!order.empty()) {
    std::printf("  worst views:");
    for (std::size_t k = 0; k < order.size() && k < 3; ++k)
      std::printf("%s %s (view %zu) %.4f px", k ? "," : "", det.used_paths[order[k]].c_str(), order[k],
                  result.view_rms_px[order[k]]);
    std::printf("\n");
  }
  if (run.has_truth) {
    const TruthFigures& t = run.truth;
    std::printf("  against the renderer's truth (%s):\n", t.truth_path.c_str());
    if (!t.param_error.empty()) {
      const std::vector<std::string> names = parameter_names(result.intrinsics.model);
      for (std::size_t i = 0; i < t.param_error.size() && i < names.size(); ++i)
        std::printf("    %-3s error %+.6f\n", names[i].c_str(), t.param_error[i]);
    } else {
      std::printf("    the truth camera is another model: no parameter comparison\n");
    }
    std::printf("    projection error vs the true camera over the observed region: RMS %.4f px, max %.4f px (%d samples)\n",
                t.projection_rms_px, t.projection_max_px, t.projection_samples);
    if (t.centre_points > 0)
      std::printf("    located centres: RMS %.4f px from the true region centroids, %.4f px from the projected "
                  "3-D centres (%d dots)\n",
                  t.centre_rms_vs_region_px, t.centre_rms_vs_projected_px, t.centre_points);
  }
  print_written(files, out_dir);
}

void print_rig_summary(const RigRun& run, const RunConfig& cfg, const std::vector<std::string>& files,
                       const std::string& out_dir) {
  const RigResult& r = run.result;
  std::printf("calibrated a rig of %zu cameras from %zu instants listed by %s (locator %s, bias %s, detect %.2f s, "
              "solve %.2f s)\n",
              r.cameras.size(), run.images.instants.size(), cfg.source.c_str(),
              run.cameras[0].detection.locator.c_str(), bias_name(cfg.calibration.bias), run.detect_s, run.solve_s);
  for (std::size_t c = 0; c < r.cameras.size(); ++c) {
    const RigCameraResult& cam = r.cameras[c];
    const CalibrationResult& res = cam.calibration;
    const int used = res.views_used();
    std::printf("  camera %s (%s, %dx%d): %d views used, RMS %.4f px\n", cam.name.c_str(), to_string(res.intrinsics.model),
                res.intrinsics.width, res.intrinsics.height, used, res.rms_reprojection_error_px);
    for (const RejectedImage& x : run.cameras[c].detection.rejected)
      std::printf("    rejected %s: %s\n", x.path.c_str(), x.reason.c_str());
    print_parameters(res, 4);
    const Pose& p = cam.cam_from_ref;
    const auto& s = cam.cam_from_ref_stddev;
    std::printf("    cam_from_%s: rotation_rad [%.6f %.6f %.6f] +- [%.6f %.6f %.6f], translation_m [%.6f %.6f %.6f] +- "
                "[%.6f %.6f %.6f], baseline %.6f m\n",
                r.cameras[0].name.c_str(), p.rotation_rad.x(), p.rotation_rad.y(), p.rotation_rad.z(), s[0], s[1], s[2],
                p.translation_m.x(), p.translation_m.y(), p.translation_m.z(), s[3], s[4], s[5],
                rig_baseline_m(p));
    if (run.has_truth && c < run.truth.size()) {
      const RigCameraTruthFigures& t = run.truth[c];
      const TruthFigures& f = run.cameras[c].truth;
      std::printf("    against the truth: baseline %.6f m (true %.6f m, error %+.6f m), rotation error %.6f deg, "
                  "translation error %.6f m; projection error vs the true camera RMS %.4f px\n",
                  t.baseline_m, t.true_baseline_m, t.baseline_m - t.true_baseline_m, t.rotation_error_rad * 180.0 / M_PI,
                  t.translation_error_m, f.projection_rms_px);
    }
  }
  int used = 0;
  for (bool u : r.instant_used) used += u ? 1 : 0;
  std::printf("  %d of %zu instants used; RMS reprojection error %.4f px over every camera\n", used,
              run.images.instants.size(), r.rms_reprojection_error_px);
  if (run.result.renumbered > 0)
    std::printf("  %d views renumbered to %s's numbering of the symmetric board\n", run.result.renumbered,
                r.cameras[0].name.c_str());
  print_written(files, out_dir);
}

int run_calibrate(const CalibrateArgs& args) {
  install_interrupt_handler();
  RunConfig cfg = load_config(args.config);
  if (args.allow_truncated) cfg.allow_truncated = true;
  if (!args.bias.empty()) {
    cfg.calibration.bias = args.bias == "model" ? BiasCorrection::model : BiasCorrection::none;
  }
  const std::string out_dir = args.out.empty() ? cfg.output_dir : args.out;
  if (args.uncertainty_range_m >= 0.0) cfg.uncertainty_range_m = args.uncertainty_range_m;
  const std::string out_what = args.out.empty() ? "'output' in " + cfg.source : "--out";
  if (cfg.is_rig()) {
    if (args.crossval) throw Error("--crossval: not for a rig (" + cfg.source + " lists cameras)");
    const RigRun run = run_rig_calibration(cfg);
    const std::vector<std::string> files = write_rig_outputs(run, cfg.grid, out_dir, out_what);
    print_rig_summary(run, cfg, files, out_dir);
    return kExitOk;
  }
  CalibrationRun run = run_calibration(cfg, std::string());
  if (args.crossval) {
    const SplitResult split = interleaved_split(run.detection, cfg);
    run.has_crossval = true;
    run.crossval_samples_px = split.diff.samples_px;
    run.crossval_diff_px = split.diff.diff_px;
    run.crossval_diff_rms_px = split.diff.rms_px;
    run.crossval_predicted_rms_px = split.predicted_rms_px;
  }
  const std::vector<std::string> files = write_outputs(run, cfg.grid, out_dir, out_what);
  print_summary(run, cfg, files, out_dir);
  return kExitOk;
}

}  // namespace

void add_calibrate_command(CLI::App& app, Runner* run) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* sub = app.add_subcommand("calibrate", "Calibrate a camera from the images a YAML config lists");
  sub->add_option("--config", args->config, "Run config (config/*.yaml shows every key)")->required();
  sub->add_option("--out", args->out, "Output directory (default: the config's 'output')");
  sub->add_option("--bias", args->bias, "none | model: overrides the config's 'bias' (default model)")
      ->check(CLI::IsMember({"none", "model"}));
  sub->add_flag("--allow-truncated", args->allow_truncated,
                "Read truncated or corrupt images with a warning (or the config's 'allow_truncated')");
  sub->add_option("--uncertainty-range", args->uncertainty_range_m,
                  "Range (m) at which the projection uncertainty is evaluated; 0 = infinity (default: the "
                  "config's uncertainty_range_m, else infinity)")
      ->check(CLI::Range(0.0, 1e9));
  sub->add_flag("--crossval", args->crossval,
                "Also calibrate the interleaved halves and add their difference (crossval.png) to report.html");
  sub->callback([run, args] { *run = [args] { return run_calibrate(*args); }; });
}

}  // namespace circlecal::app

#include "pipeline.hpp"

#include "commands.hpp"
#include "interrupt.hpp"
#include "progress.hpp"

#include <circlecal/atomic_file.hpp>
#include <circlecal/calib_plots.hpp>
#include <circlecal/report_html.hpp>
#include <circlecal/detections_io.hpp>
#include <circlecal/error.hpp>
#include <circlecal/locate.hpp>

#include <chrono>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>

namespace circlecal::app {
namespace fs = std::filesystem;

namespace {

std::string grid_text(const GridSpec& g) {
  return std::string(to_string(g.kind)) + ":" + std::to_string(g.cols) + "x" + std::to_string(g.rows);
}

}  // namespace

std::string OutputLayout::file_name(const std::string& base) const {
  if (!rig) return base;
  if (base == "camera.yaml" || base == "camera.cameramodel") return "camera-" + name + base.substr(6);
  return "camera-" + name + "-" + base;
}

const char* bias_name(BiasCorrection bias) { return bias == BiasCorrection::model ? "model" : "none"; }

void require_one_camera(const RunConfig& cfg) {
  if (cfg.is_rig())
    throw Error(cfg.source + ": lists cameras (a rig): only `calibrate` runs a rig (docs/rigs.md); this command takes "
                "one camera's config (images, camera)");
}

DetectionRun detect_views(const RunConfig& cfg, const std::string& locator) {
  require_one_camera(cfg);
  return detect_image_files(cfg, expand_image_globs(cfg), cfg.polarity, locator, cfg.source);
}

DetectionRun detect_image_files(const RunConfig& cfg, const std::vector<std::string>& images, Polarity polarity,
                                const std::string& locator, const std::string& listed_by) {
  DetectionRun run;
  run.locator = !locator.empty() ? locator : !cfg.locators.empty() ? cfg.locators.front() : default_locator_name();
  std::string why;
  const GridLocators locators = make_grid_locators(run.locator, kDefaultFallbackLocator, {}, &why);
  if (!locators.locator) throw Error(why);

  GridDetectOptions detect;
  detect.candidates.polarity = polarity;
  detect.order.allow_partial = cfg.partial;
  BatchOptions batch;
  batch.threads = cfg.threads;
  batch.image_read.allow_truncated = cfg.allow_truncated;
  batch.progress = progress_bar_on_terminal("detect");
  batch.cancelled = [] { return interrupted(); };
  // Only the points go on (views, detections.vnl): each image's located dots and candidates
  // are dropped as it is done, so that memory grows by little more than the points.
  batch.on_result = [](ImageDetection& d) {
    std::vector<LocateResult>().swap(d.observation.located);
    std::vector<DotCandidate>().swap(d.observation.dots);
  };
  const auto t0 = std::chrono::steady_clock::now();
  run.detections = detect_grids_in_files(images, cfg.grid, detect, *locators.locator, locators.fallback.get(), batch);
  run.detect_s = seconds_since(t0);
  throw_if_interrupted();
  for (const ImageDetection& d : run.detections)
    if (!d.read_ok) throw Error(d.error + " (listed by " + listed_by + ")");
  for (const ImageDetection& d : run.detections)
    if (!d.warning.empty()) std::fprintf(stderr, "warning: %s (listed by %s)\n", d.warning.c_str(), listed_by.c_str());

  for (const ImageDetection& d : run.detections) {
    if (!d.observation.usable()) {
      run.rejected.push_back({d.path, std::string(to_string(d.observation.status)) + ": " + d.observation.message});
      continue;
    }
    if (run.width == 0) {
      run.width = d.width;
      run.height = d.height;
    } else if (d.width != run.width || d.height != run.height) {
      throw Error("image '" + d.path + "' is " + std::to_string(d.width) + "x" + std::to_string(d.height) +
                  ", the others " + std::to_string(run.width) + "x" + std::to_string(run.height) +
                  ": one camera, one image size");
    }
    run.views.push_back({d.observation.points_px, d.observation.found() ? std::vector<bool>{} : d.observation.present});
    run.used_paths.push_back(d.path);
  }
  if (run.views.empty()) {
    why.clear();
    for (std::size_t i = 0; i < run.rejected.size() && i < 5; ++i)
      why += "\n  " + run.rejected[i].path + ": " + run.rejected[i].reason;
    if (run.rejected.size() > 5) why += "\n  ... and " + std::to_string(run.rejected.size() - 5) + " more";
    throw Error("no image listed by " + listed_by + " shows the complete grid " + grid_text(cfg.grid) +
                " (locator " + run.locator + "):" + why);
  }
  return run;
}

CalibrationRun calibrate_views(const DetectionRun& detection, const GridSpec& grid, const CalibrationOptions& options,
                               const RenderTruth* truth, const std::string& truth_path) {
  CalibrationRun run;
  run.detection = detection;
  run.options = options;
  const auto t0 = std::chrono::steady_clock::now();
  run.result = calibrate(detection.views, grid, detection.width, detection.height, options);
  run.solve_s = seconds_since(t0);
  throw_if_interrupted();
  if (!run.result.ok())
    throw Error("calibration failed (locator " + detection.locator + ", bias " + bias_name(options.bias) +
                "): " + to_string(run.result.status) + ": " + run.result.message);
  if (truth) {
    run.truth = compare_with_truth(run, *truth, truth_path);
    run.has_truth = true;
  }
  return run;
}

CalibrationRun run_calibration(const RunConfig& cfg, const std::string& locator) {
  std::optional<RenderTruth> truth;
  if (!cfg.truth_path.empty()) truth = read_truth(cfg.truth_path);  // fail before the long part
  const DetectionRun detection = detect_views(cfg, locator);
  CalibrationRun run = calibrate_views(detection, cfg.grid, cfg.calibration, truth ? &*truth : nullptr, cfg.truth_path);
  run.uncertainty_range_m = cfg.uncertainty_range_m;
  return run;
}

UncertaintySummary uncertainty_of(const CalibrationRun& run) {
  UncertaintyOptions options;
  options.range_m = run.uncertainty_range_m;
  return summarise_uncertainty(run.result, observed_region(run), options);
}

std::vector<Eigen::Vector2d> observed_region(const CalibrationRun& run) {
  std::vector<Eigen::Vector2d> points;
  const auto& views = run.detection.views;
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (v < run.result.view_used.size() && !run.result.view_used[v]) continue;
    for (std::size_t i = 0; i < views[v].points_px.size(); ++i)
      if (views[v].observed(i)) points.push_back(views[v].points_px[i]);
  }
  return points;
}

TruthFigures compare_with_truth(const CalibrationRun& run, const RenderTruth& truth, const std::string& truth_path) {
  TruthFigures t;
  t.truth_path = truth_path;
  const CameraIntrinsics& est = run.result.intrinsics;
  if (truth.camera.model == est.model && truth.camera.params.size() == est.params.size())
    for (std::size_t i = 0; i < est.params.size(); ++i) t.param_error.push_back(est.params[i] - truth.camera.params[i]);
  const ProjectionDiffResult d = projection_difference(est, truth.camera, observed_region(run));
  t.projection_rms_px = d.rms_px;
  t.projection_max_px = d.max_px;
  t.projection_samples = d.count;

  // Located centres against the true ones. The truth's order and ours may differ by the
  // pattern's symmetry, so each located point is matched to the nearest true projected
  // centre, within a quarter of the distance to the next one.
  std::map<std::string, const ViewTruth*> by_name;
  for (const ViewTruth& v : truth.views) by_name[fs::path(v.image).filename().string()] = &v;
  double sum_region = 0.0, sum_projected = 0.0;
  const auto& views = run.detection.views;
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (v < run.result.view_used.size() && !run.result.view_used[v]) continue;
    const auto it = by_name.find(fs::path(run.detection.used_paths[v]).filename().string());
    if (it == by_name.end()) continue;
    const std::vector<RenderedDot>& dots = it->second->dots;
    for (std::size_t i = 0; i < views[v].points_px.size(); ++i) {
      if (!views[v].observed(i)) continue;
      const Eigen::Vector2d& p = views[v].points_px[i];
      double best = std::numeric_limits<double>::infinity(), second = best;
      const RenderedDot* match = nullptr;
      for (const RenderedDot& dot : dots) {
        const double dist = (dot.projected_center_px - p).norm();
        if (dist < best) {
          second = best;
          best = dist;
          match = &dot;
        } else if (dist < second) {
          second = dist;
        }
      }
      if (!match || !match->in_frame || !(best < 0.25 * second)) continue;
      sum_region += (p - match->region_centroid_px).squaredNorm();
      sum_projected += (p - match->projected_center_px).squaredNorm();
      ++t.centre_points;
    }
  }
  if (t.centre_points > 0) {
    t.centre_rms_vs_region_px = std::sqrt(sum_region / t.centre_points);
    t.centre_rms_vs_projected_px = std::sqrt(sum_projected / t.centre_points);
  }
  return t;
}

OutputSet::~OutputSet() {
  if (committed_) return;
  discard_staged_files(staged_);
  std::error_code ec;
  for (auto it = created_dirs_.rbegin(); it != created_dirs_.rend(); ++it) fs::remove(*it, ec);  // only if empty
}

void OutputSet::make_directory(const std::string& dir, const std::string& what) {
  std::error_code ec;
  const fs::path p = fs::absolute(dir, ec).lexically_normal();
  std::vector<std::string> missing;
  for (fs::path q = p; !q.empty() && q != q.root_path(); q = q.parent_path()) {
    if (fs::exists(fs::symlink_status(q, ec))) break;
    if (q.filename().empty()) continue;  // a trailing '/'
    missing.insert(missing.begin(), q.string());
  }
  if (fs::exists(p, ec) && !fs::is_directory(p, ec))
    throw Error("cannot create output directory '" + dir + "' (" + what + "): it exists and is not a directory");
  for (const std::string& m : missing) {
    if (!fs::create_directory(m, ec) && ec) {
      throw Error("cannot create output directory '" + dir + "' (" + what + "): " + m + ": " + ec.message());
    }
    created_dirs_.push_back(m);
  }
}

std::string OutputSet::stage(const std::string& target) {
  std::string staged = make_staging_path(target);
  staged_.push_back({staged, target});
  targets_.push_back(target);
  return staged;
}

std::string OutputSet::write(const std::string& target, const std::function<void(const std::string&)>& writer) {
  const std::string staged = stage(target);
  try {
    writer(staged);
  } catch (const Error& e) {
    // The writer names the staged file; the user knows the target.
    std::string why = e.what();
    const std::string prefix = "cannot write '" + staged + "': ";
    if (why.rfind(prefix, 0) == 0) why.erase(0, prefix.size());
    throw Error("cannot write '" + target + "': " + why);
  }
  return staged;
}

void OutputSet::commit() {
  const SigintBlock block;  // the renames are not split by Ctrl-C
  throw_if_interrupted();
  commit_staged_files(staged_);
  committed_ = true;
}

void stage_outputs(OutputSet* set, const CalibrationRun& run, const GridSpec& grid, const std::string& out_dir,
                   const std::string& out_what, const OutputLayout& layout) {
  set->make_directory(out_dir, out_what);
  const fs::path out(out_dir);
  const CalibrationResult& r = run.result;
  const DetectionRun& det = run.detection;
  // Each file is written under its staged name; an error names the file it was for.
  std::map<std::string, std::string> staged_of;  // output name -> its staged file (report.html inlines the PNGs)
  auto write = [&](const std::string& name, const std::function<void(const std::string&)>& writer) {
    staged_of[name] = set->write((out / layout.file_name(name)).string(), writer);
  };
  ReportExtras extras;
  extras.locator = det.locator;
  extras.bias = bias_name(run.options.bias);
  extras.timings_s = {{"detect", det.detect_s}, {"solve", run.solve_s}};
  extras.image_paths = det.used_paths;
  extras.rejected_images = det.rejected;
  extras.has_truth = run.has_truth;
  extras.truth = run.truth;
  const UncertaintySummary uncertainty = uncertainty_of(run);
  extras.has_uncertainty = uncertainty.observed.count > 0;
  extras.uncertainty_range_m = uncertainty.range_m;
  extras.uncertainty_rms_px_observed = uncertainty.observed.rms_px;
  extras.uncertainty_max_px_observed = uncertainty.observed.max_px;
  extras.uncertainty_rms_px_image = uncertainty.image.rms_px;
  extras.observed_region_px = convex_hull(observed_region(run));
  write("camera.yaml", [&](const std::string& p) { write_opencv_yaml(p, r); });
  write("camera_info.yaml", [&](const std::string& p) { write_ros_camera_info(p, r, layout.name); });
  if (r.intrinsics.model != CameraModel::fisheye4)
    write("camera.cameramodel", [&](const std::string& p) { write_mrcal_cameramodel(p, r, layout.rt_cam_ref); });
  write("report.json", [&](const std::string& p) { write_report_json(p, r, extras); });
  write("detections.vnl", [&](const std::string& p) {
    write_file_atomically(p, format_detections(det.detections, grid, DetectionsFormat::circlecal));
  });
  write("residuals.png", [&](const std::string& p) { plot_residuals(p, det.views, r); });
  std::vector<std::string> labels;
  for (std::size_t i = 0; i < r.view_rms_px.size(); ++i) labels.push_back(std::to_string(i));
  write("view_rms.png",
        [&](const std::string& p) { plot_view_rms(p, r.view_rms_px, labels, r.rms_reprojection_error_px); });
  std::vector<ViewObservation> used;
  for (std::size_t v = 0; v < det.views.size(); ++v)
    if (v >= r.view_used.size() || r.view_used[v]) used.push_back(det.views[v]);
  write("coverage.png", [&](const std::string& p) { plot_coverage(p, r.intrinsics.width, r.intrinsics.height, used); });
  write("bias.png", [&](const std::string& p) { plot_bias(p, det.views, r); });
  if (extras.has_uncertainty)
    write("uncertainty.png", [&](const std::string& p) {
      const std::string at = uncertainty.range_m > 0.0 ? std::to_string(uncertainty.range_m) + " m" : "infinity";
      plot_heat_map(p, r.intrinsics.width, r.intrinsics.height, uncertainty.image_samples_px, uncertainty.image.sigma_px,
                    uncertainty.step_px, "projection uncertainty (rms-stdev, 1 sigma) at " + at +
                    "; outline: observed region", convex_hull(observed_region(run)));
    });
  if (run.has_crossval)
    write("crossval.png", [&](const std::string& p) {
      plot_heat_map(p, r.intrinsics.width, r.intrinsics.height, run.crossval_samples_px, run.crossval_diff_px, 16.0,
                    "cross-validation: |model A - model B| (interleaved halves), px", convex_hull(run.crossval_samples_px));
    });
  write("report.html", [&](const std::string& p) {
    HtmlReportInput html;
    html.result = &r;
    html.extras = extras;
    html.views = det.views;
    html.has_crossval = run.has_crossval;
    html.crossval_diff_rms_px = run.crossval_diff_rms_px;
    html.crossval_predicted_rms_px = run.crossval_predicted_rms_px;
    for (const auto& [caption, name] :
         std::vector<std::pair<std::string, std::string>>{{"residual vectors (all views)", "residuals.png"},
                                                          {"per-view RMS", "view_rms.png"},
                                                          {"coverage", "coverage.png"},
                                                          {"projection uncertainty", "uncertainty.png"},
                                                          {"bias model", "bias.png"},
                                                          {"cross-validation difference", "crossval.png"}})
      if (staged_of.count(name)) html.plots.emplace_back(caption, staged_of[name]);
    write_report_html(p, html);
  });
}

std::vector<std::string> write_outputs(const CalibrationRun& run, const GridSpec& grid, const std::string& out_dir,
                                       const std::string& out_what) {
  OutputSet set;
  stage_outputs(&set, run, grid, out_dir, out_what, OutputLayout{});
  set.commit();
  return set.targets();
}

}  // namespace circlecal::app

// calib_circles crossval --config FILE [--out DIR] [--random N] [--seed S]
//   [--uncertainty-range M]: mrcal's cross-validation. The views are detected once, split
// into two disjoint halves (interleaved: even / odd views; --random N: N seeded random
// splits), each half is calibrated on its own, and the two models are compared with the
// implied rotation fitted (projection_diff.hpp) over the region both halves observed. The
// difference is set against the combined uncertainty of the two halves over the same
// samples, predicted_rms = sqrt(mean(sigma_A^2 + sigma_B^2)) (mrcal rms-stdev, at the
// uncertainty range). mrcal's criterion: a model that fits the data gives a difference of
// about the predicted figure; more than twice it means the model does not fit (an
// unmodelled effect: a lens model too simple, a warped board, bad detections).
#include "commands.hpp"
#include "crossval.hpp"
#include "interrupt.hpp"
#include "pipeline.hpp"

#include <circlecal/atomic_file.hpp>
#include <circlecal/calib_io.hpp>
#include <circlecal/calib_plots.hpp>
#include <circlecal/config.hpp>
#include <circlecal/error.hpp>
#include <circlecal/projection_diff.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numeric>
#include <random>

namespace circlecal::app {
namespace {

constexpr double kNotFitRatio = 2.0;

struct CrossvalArgs {
  std::string config;
  std::string out;
  int random = 0;
  std::uint64_t seed = 1;
  double uncertainty_range_m = -1.0;
  bool allow_truncated = false;
};

DetectionRun subset(const DetectionRun& all, const std::vector<int>& views) {
  DetectionRun d = all;
  d.views.clear();
  d.used_paths.clear();
  for (int v : views) {
    d.views.push_back(all.views[static_cast<std::size_t>(v)]);
    d.used_paths.push_back(all.used_paths[static_cast<std::size_t>(v)]);
  }
  return d;
}

}  // namespace

SplitResult run_split(const DetectionRun& det, const RunConfig& cfg, std::vector<int> a, std::vector<int> b) {
  SplitResult s;
  s.a = std::move(a);
  s.b = std::move(b);
  s.run_a = calibrate_views(subset(det, s.a), cfg.grid, cfg.calibration, nullptr, "");
  s.run_b = calibrate_views(subset(det, s.b), cfg.grid, cfg.calibration, nullptr, "");
  s.run_a.uncertainty_range_m = s.run_b.uncertainty_range_m = cfg.uncertainty_range_m;
  // The region both halves observed: the union of their observed dots.
  std::vector<Eigen::Vector2d> region = observed_region(s.run_a);
  const std::vector<Eigen::Vector2d> rb = observed_region(s.run_b);
  region.insert(region.end(), rb.begin(), rb.end());
  s.diff = projection_difference(s.run_a.result.intrinsics, s.run_b.result.intrinsics, region);
  UncertaintyOptions uo;
  uo.range_m = cfg.uncertainty_range_m;
  const ProjectionUncertainty ua = projection_uncertainty(s.run_a.result, s.diff.samples_px, uo);
  const ProjectionUncertainty ub = projection_uncertainty(s.run_b.result, s.diff.samples_px, uo);
  double sum2 = 0.0;
  for (std::size_t k = 0; k < s.diff.samples_px.size(); ++k) {
    const double sa = ua.sigma_px[k], sb = ub.sigma_px[k];
    if (!std::isfinite(sa) || !std::isfinite(sb) || !std::isfinite(s.diff.diff_px[k])) continue;
    sum2 += sa * sa + sb * sb;
    ++s.predicted_samples;
  }
  if (s.predicted_samples > 0) s.predicted_rms_px = std::sqrt(sum2 / s.predicted_samples);
  return s;
}

SplitResult interleaved_split(const DetectionRun& det, const RunConfig& cfg) {
  const int n = static_cast<int>(det.views.size());
  if (n < 6)
    throw Error("cross-validation needs at least 6 views showing the grid (3 per half), " + cfg.source + " gives " +
                std::to_string(n));
  std::vector<int> a, b;
  for (int v = 0; v < n; ++v) (v % 2 == 0 ? a : b).push_back(v);
  return run_split(det, cfg, a, b);
}

namespace {

nlohmann::json split_json(const SplitResult& s, const DetectionRun& det, const std::string& kind) {
  nlohmann::json j;
  j["kind"] = kind;
  auto names = [&](const std::vector<int>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (int i : v) a.push_back(det.used_paths[static_cast<std::size_t>(i)]);
    return a;
  };
  j["a_views"] = names(s.a);
  j["b_views"] = names(s.b);
  j["diff_rms_px"] = s.diff.rms_px;
  j["diff_max_px"] = s.diff.max_px;
  j["samples"] = s.diff.count;
  j["predicted_rms_px"] = s.predicted_rms_px;
  j["ratio"] = s.predicted_rms_px > 0.0 ? nlohmann::json(s.diff.rms_px / s.predicted_rms_px) : nlohmann::json(nullptr);
  j["a_rms_reprojection_px"] = s.run_a.result.rms_reprojection_error_px;
  j["b_rms_reprojection_px"] = s.run_b.result.rms_reprojection_error_px;
  return j;
}

int run_crossval(const CrossvalArgs& args) {
  install_interrupt_handler();
  RunConfig cfg = load_config(args.config);
  if (args.allow_truncated) cfg.allow_truncated = true;
  if (args.uncertainty_range_m >= 0.0) cfg.uncertainty_range_m = args.uncertainty_range_m;
  const std::string out_dir = args.out.empty() ? (std::filesystem::path(cfg.output_dir) / "crossval").string() : args.out;
  const DetectionRun det = detect_views(cfg, std::string());
  const int n = static_cast<int>(det.views.size());
  if (n < 6)
    throw Error("cross-validation needs at least 6 views showing the grid (3 per half), " + cfg.source + " gives " +
                std::to_string(n));
  std::vector<SplitResult> splits;
  std::vector<std::string> kinds;
  if (args.random <= 0) {
    splits.push_back(interleaved_split(det, cfg));
    kinds.push_back("interleaved");
  } else {
    std::mt19937_64 rng(args.seed);
    for (int k = 0; k < args.random; ++k) {
      std::vector<int> order(static_cast<std::size_t>(n));
      std::iota(order.begin(), order.end(), 0);
      std::shuffle(order.begin(), order.end(), rng);
      std::vector<int> a(order.begin(), order.begin() + n / 2), b(order.begin() + n / 2, order.end());
      std::sort(a.begin(), a.end());
      std::sort(b.begin(), b.end());
      splits.push_back(run_split(det, cfg, a, b));
      kinds.push_back("random");
    }
  }
  double diff_sum = 0.0, pred_sum = 0.0;
  for (const SplitResult& s : splits) {
    diff_sum += s.diff.rms_px;
    pred_sum += s.predicted_rms_px;
  }
  const double diff = diff_sum / splits.size(), predicted = pred_sum / splits.size();
  const double ratio = predicted > 0.0 ? diff / predicted : std::numeric_limits<double>::infinity();
  const bool fits = ratio <= kNotFitRatio;

  nlohmann::json j;
  j["config"] = cfg.source;
  j["views"] = n;
  j["uncertainty_range_m"] = cfg.uncertainty_range_m > 0.0 ? nlohmann::json(cfg.uncertainty_range_m) : nlohmann::json(nullptr);
  j["diff_rms_px"] = diff;
  j["predicted_rms_px"] = predicted;
  j["ratio"] = std::isfinite(ratio) ? nlohmann::json(ratio) : nlohmann::json(nullptr);
  j["verdict"] = fits ? "consistent" : "does not fit";
  j["criterion"] = "mrcal: the difference of two halves' models should be about their combined uncertainty "
                   "sqrt(sigma_A^2 + sigma_B^2); more than 2x it means the model does not fit the data";
  nlohmann::json js = nlohmann::json::array();
  for (std::size_t k = 0; k < splits.size(); ++k) js.push_back(split_json(splits[k], det, kinds[k]));
  j["splits"] = js;

  OutputSet set;
  set.make_directory(out_dir, args.out.empty() ? "the config's 'output'/crossval" : "--out");
  const std::filesystem::path out(out_dir);
  const SplitResult& first = splits.front();
  write_file_atomically(set.stage((out / "crossval.json").string()), j.dump(2) + "\n");
  write_opencv_yaml(set.stage((out / "camera-A.yaml").string()), first.run_a.result);
  write_opencv_yaml(set.stage((out / "camera-B.yaml").string()), first.run_b.result);
  if (first.run_a.result.intrinsics.model != CameraModel::fisheye4) {
    write_mrcal_cameramodel(set.stage((out / "camera-A.cameramodel").string()), first.run_a.result);
    write_mrcal_cameramodel(set.stage((out / "camera-B.cameramodel").string()), first.run_b.result);
  }
  const CameraIntrinsics& ca = first.run_a.result.intrinsics;
  plot_heat_map(set.stage((out / "crossval.png").string()), ca.width, ca.height, first.diff.samples_px,
                first.diff.diff_px, 16.0, "cross-validation: |model A - model B| (" + kinds.front() + " halves), px",
                convex_hull(first.diff.samples_px));
  set.commit();

  std::printf("cross-validation of %s: %d views, %zu %s split%s\n", cfg.source.c_str(), n, splits.size(),
              kinds.front().c_str(), splits.size() == 1 ? "" : "s");
  for (std::size_t k = 0; k < splits.size(); ++k)
    std::printf("  split %zu: %zu + %zu views, difference RMS %.4f px (max %.4f), predicted %.4f px, ratio %.2f\n", k,
                splits[k].a.size(), splits[k].b.size(), splits[k].diff.rms_px, splits[k].diff.max_px,
                splits[k].predicted_rms_px,
                splits[k].predicted_rms_px > 0.0 ? splits[k].diff.rms_px / splits[k].predicted_rms_px : 0.0);
  std::printf("  difference %.4f px, predicted (combined uncertainty) %.4f px, ratio %.2f: %s\n", diff, predicted,
              ratio, fits ? "consistent" : "DOES NOT FIT");
  std::printf("  mrcal's criterion: the difference should be about the combined uncertainty of the two halves; "
              "more than 2x it means the model does not fit the data\n");
  std::printf("  wrote %s/{crossval.json,camera-A.yaml,camera-B.yaml,...,crossval.png}\n", out_dir.c_str());
  return kExitOk;
}

}  // namespace

void add_crossval_command(CLI::App& app, Runner* run) {
  auto args = std::make_shared<CrossvalArgs>();
  CLI::App* sub = app.add_subcommand("crossval", "Cross-validation: calibrate two halves of the views and diff them");
  sub->add_option("--config", args->config, "Run config (config/*.yaml)")->required();
  sub->add_option("--out", args->out, "Output directory (default: the config's 'output'/crossval)");
  sub->add_option("--random", args->random, "N random seeded splits instead of the interleaved one")
      ->check(CLI::Range(1, 1000));
  sub->add_option("--seed", args->seed, "Seed of the random splits (default 1)");
  sub->add_option("--uncertainty-range", args->uncertainty_range_m,
                  "Range (m) of the predicted uncertainty; 0 = infinity (default: the config's)")
      ->check(CLI::Range(0.0, 1e9));
  sub->add_flag("--allow-truncated", args->allow_truncated, "Read truncated or corrupt images with a warning");
  sub->callback([run, args] { *run = [args] { return run_crossval(*args); }; });
}

}  // namespace circlecal::app

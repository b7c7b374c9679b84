// Every locator on the real photographs in ../shared/data/real: the same views for each
// (those every locator found), calibrated whole and as two disjoint halves (even and odd
// views), with the RMS reprojection error and the projection difference between the two
// halves' cameras over the observed region (mrcal's cross-validation). Without ground
// truth these are the evidence a locator can give: a lower RMS with halves that agree.
//
//   build/bench/real_bench [--out docs/real_benchmark.md] [CONFIG...]
// The configs default to config/real_circle_regular.yaml and config/real_circle_hexagonal.yaml;
// a config whose images are missing (no ../shared) is skipped with a message.
#include "bench_util.hpp"

#include <circlecal/batch.hpp>
#include <circlecal/calibrate.hpp>
#include <circlecal/config.hpp>
#include <circlecal/error.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/projection_diff.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

using namespace circlecal;

namespace {

struct Row {
  std::string locator;
  int found = 0;
  CalibrationResult all, half[2];
  double halves_diff_px = NAN;
};

std::string set_table(const RunConfig& cfg, const std::vector<std::string>& images, int* exit_code) {
  const std::vector<std::string> names = locator_names();
  std::vector<std::vector<ImageDetection>> det(names.size());
  std::size_t most = 0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    GridDetectOptions o;
    o.locator = names[i];
    o.candidates.polarity = cfg.polarity;
    det[i] = detect_grids_in_files(images, cfg.grid, o);
    std::size_t n = 0;
    for (const auto& d : det[i]) n += d.observation.found();
    most = std::max(most, n);
  }
  // The common views: found by every locator that found at least half of the most.
  std::vector<std::size_t> common;
  for (std::size_t v = 0; v < images.size(); ++v) {
    bool all = true;
    for (std::size_t i = 0; i < names.size(); ++i) {
      std::size_t n = 0;
      for (const auto& d : det[i]) n += d.observation.found();
      if (2 * n < most) continue;
      all = all && det[i][v].observation.found();
    }
    if (all) common.push_back(v);
  }
  std::vector<Row> rows;
  int width = 0, height = 0;
  for (const auto& d : det[0]) {
    if (d.read_ok) {
      width = d.width;
      height = d.height;
      break;
    }
  }
  for (std::size_t i = 0; i < names.size(); ++i) {
    Row r;
    r.locator = names[i];
    for (const auto& d : det[i]) r.found += d.observation.found();
    std::vector<ViewObservation> all, half[2];
    for (std::size_t k = 0; k < common.size(); ++k) {
      const ViewObservation v{det[i][common[k]].observation.points_px};
      all.push_back(v);
      half[k % 2].push_back(v);
    }
    r.all = calibrate(all, cfg.grid, width, height, cfg.calibration);
    for (int h = 0; h < 2; ++h) r.half[h] = calibrate(half[h], cfg.grid, width, height, cfg.calibration);
    if (r.half[0].ok() && r.half[1].ok()) {
      std::vector<Eigen::Vector2d> region;
      for (const auto& v : all) region.insert(region.end(), v.points_px.begin(), v.points_px.end());
      r.halves_diff_px = projection_difference(r.half[0].intrinsics, r.half[1].intrinsics, region).rms_px;
    }
    rows.push_back(std::move(r));
  }
  double best_rms = INFINITY;
  for (const Row& r : rows)
    if (r.all.ok()) best_rms = std::min(best_rms, r.all.rms_reprojection_error_px);
  std::string t = "### " + std::filesystem::path(cfg.source).filename().string() + "\n\n" + std::to_string(common.size()) + " common views of " +
                  std::to_string(images.size()) + " (halves: even and odd common views).\n\n";
  t += "| locator | grids found | RMS px | RMS / best | fx ± σ px | halves' projection diff px |\n|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    t += "| " + r.locator + " | " + std::to_string(r.found) + "/" + std::to_string(images.size()) + " | ";
    if (!r.all.ok()) {
      t += "failed: " + r.all.message + " | | | |\n";
      continue;
    }
    t += bench::fmt(r.all.rms_reprojection_error_px, "%.4f") + " | " +
         bench::fmt(r.all.rms_reprojection_error_px / best_rms, "%.2f") + " | " +
         bench::fmt(r.all.intrinsics.params[0], "%.1f") + " ± " +
         bench::fmt(r.all.param_stddev.empty() ? NAN : r.all.param_stddev[0], "%.1f") + " | " +
         bench::fmt(r.halves_diff_px, "%.3f") + " |\n";
  }
  if (common.size() < 3) *exit_code = 1;
  return t + "\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  std::vector<std::string> configs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out = argv[++i];
    else configs.push_back(a);
  }
  if (configs.empty()) {
    configs = {std::string(CIRCLECAL_SOURCE_DIR) + "/config/real_circle_regular.yaml",
               std::string(CIRCLECAL_SOURCE_DIR) + "/config/real_circle_hexagonal.yaml"};
  }
  std::string md =
      "# Locators on real photographs\n\nbuild/bench/real_bench (bench/real_bench.cpp): every locator on the same "
      "views of each set, bias model on, calibrated whole and as two disjoint halves. The halves' projection "
      "difference (RMS over the observed region, implied rotation fitted) is mrcal's cross-validation: it should be "
      "about the two halves' combined uncertainty.\n\n";
  int exit_code = 0;
  for (const std::string& path : configs) {
    try {
      const RunConfig cfg = load_config(path);
      const std::vector<std::string> images = expand_image_globs(cfg);
      const std::string t = set_table(cfg, images, &exit_code);
      std::printf("%s", t.c_str());
      md += t;
    } catch (const Error& e) {
      std::fprintf(stderr, "skipping %s: %s\n", path.c_str(), e.what());
    }
  }
  const int w = bench::write_report(out, md);
  return exit_code != 0 ? exit_code : w;
}

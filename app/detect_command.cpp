// calib_circles detect: ordered grid observations for each image, as a vnlog or as mrcal's
// corners cache.
#include "commands.hpp"
#include "progress.hpp"

#include <circlecal/batch.hpp>
#include <circlecal/detections_io.hpp>
#include <circlecal/error.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/target_formats.hpp>
#include <circlecal/overlay.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <mutex>

namespace circlecal::app {
namespace {

struct DetectArgs {
  std::string grid;
  std::string polarity = "auto";
  std::string method;
  std::string format = "circlecal";
  std::string draw_dir;
  std::string partial = "on";
  int threads = 0;
  bool allow_truncated = false;
  std::vector<std::string> images;
};

int run_detect(const DetectArgs& args) {
  std::string why;
  auto grid = parse_grid_notation(args.grid, &why);
  if (!grid) {
    std::cerr << "error: --grid: " << why << "\n";
    return kExitUsage;
  }
  if (args.format == "mrcal" && grid->kind != GridKind::symmetric) {
    std::cerr << "error: --format mrcal: mrcal's corners cache holds square grids only; '" << args.grid
              << "' is " << to_string(grid->kind) << " (use --format circlecal)\n";
    return kExitUsage;
  }
  GridDetectOptions options;
  options.candidates.polarity = polarity_from(args.polarity);
  options.order.allow_partial = args.partial == "on";
  const GridLocators locators = make_grid_locators(args.method, kDefaultFallbackLocator, {}, &why);
  if (!locators.locator) {
    std::cerr << "error: --method: " << why << "\n";
    return kExitUsage;
  }
  if (!args.draw_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(args.draw_dir, ec);
    if (ec) {
      std::cerr << "error: --draw: cannot create directory '" << args.draw_dir << "': " << ec.message() << "\n";
      return kExitInputError;
    }
  }

  BatchOptions batch;
  batch.threads = args.threads;
  batch.image_read.allow_truncated = args.allow_truncated;
  batch.progress = progress_bar_on_terminal("detect");
  std::mutex draw_errors_mutex;
  std::vector<std::string> draw_errors;
  if (!args.draw_dir.empty())
    batch.on_image = [&](const ImageDetection& d, const GrayImage& image) {
      const std::string stem = std::filesystem::path(d.path).stem().string();
      const std::string out = (std::filesystem::path(args.draw_dir) / (stem + ".png")).string();
      try {
        write_detection_overlay(out, image, *grid, d.observation);
      } catch (const Error& e) {
        std::lock_guard<std::mutex> lock(draw_errors_mutex);
        draw_errors.push_back(e.what());
      }
    };
  // Results are written as they come, in input order, and not kept: memory does not grow
  // with the number of images.
  const DetectionsFormat format = args.format == "mrcal" ? DetectionsFormat::mrcal : DetectionsFormat::circlecal;
  const bool bar = static_cast<bool>(batch.progress);
  int exit_code = kExitOk;
  int found = 0;
  std::fputs(format_detections_header(format).c_str(), stdout);
  batch.keep_results = false;
  batch.on_result = [&](ImageDetection& d) {
    std::string messages;
    if (!d.read_ok) {
      messages = "error: " + d.error + "\n";
      exit_code = kExitInputError;
    } else {
      if (!d.warning.empty()) messages += "warning: " + d.warning + "\n";
      const GridObservation& obs = d.observation;
      if (!obs.usable()) {
        messages += d.path + ": no grid: " + to_string(obs.status) + ": " + obs.message + "\n";
      } else {
        ++found;
        if (!obs.found()) messages += d.path + ": " + obs.message + "\n";  // "partial: 112 of 140 dots"
        if (obs.fallback_dots > 0)
          messages += d.path + ": " + std::to_string(obs.fallback_dots) + " dot(s) located by the fallback locator " +
                      std::string(locators.fallback->name()) + "\n";
      }
    }
    if (!messages.empty()) std::fputs(((bar ? "\r\033[K" : "") + messages).c_str(), stderr);  // over the bar
    std::fputs(format_detection_rows(d, *grid, format).c_str(), stdout);
  };
  detect_grids_in_files(args.images, *grid, options, *locators.locator, locators.fallback.get(), batch);
  std::fflush(stdout);
  for (const std::string& e : draw_errors) {
    std::cerr << "error: " << e << "\n";
    exit_code = kExitInputError;
  }
  std::cerr << "detect: " << found << " of " << args.images.size() << " images have the " << args.grid << " grid\n";
  return exit_code;
}

}  // namespace

void add_detect_command(CLI::App& app, Runner* run) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* sub = app.add_subcommand("detect", "Detect and order the circle grid in each image (vnlog)");
  sub->add_option("--grid", args->grid, "KIND:COLSxROWS, e.g. symmetric:10x8, asymmetric:4x11, hexagonal:14x24; or BoofCV's boofcv-grid:ROWSxCOLS, boofcv-hexagonal:ROWSxCOLS")
      ->required();
  sub->add_option("--polarity", args->polarity, "Dot polarity")->check(CLI::IsMember({"dark", "light", "auto"}));
  sub->add_option("--method", args->method, "Centre locator (calib_circles locate --list-methods)");
  sub->add_option("--format", args->format, "circlecal: # image row col x y; mrcal: corners cache")
      ->check(CLI::IsMember({"circlecal", "mrcal"}));
  sub->add_option("--draw", args->draw_dir, "Write an overlay PNG per image into this directory");
  sub->add_option("--partial", args->partial,
                  "on: also report grids with dots missing where every found dot's index is unambiguous "
                  "(only the found points are printed); off: complete grids only")
      ->check(CLI::IsMember({"on", "off"}));
  sub->add_option("--threads", args->threads, "Worker threads (0: all cores)")->check(CLI::Range(0, 256));
  sub->add_flag("--allow-truncated", args->allow_truncated, "Read truncated or corrupt images with a warning");
  sub->add_option("IMAGE", args->images, "Image files")->required();
  sub->callback([run, args] { *run = [args] { return run_detect(*args); }; });
}

}  // namespace circlecal::app

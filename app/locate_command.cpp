// calib_circles locate: every dot in each image, with a sub-pixel centre, as a vnlog.
#include "commands.hpp"

#include <circlecal/dots.hpp>
#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/truth.hpp>

#include <Eigen/Core>
#include <cmath>
#include <filesystem>

#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <optional>

namespace circlecal::app {
namespace {

struct LocateArgs {
  std::string method;
  std::string polarity = "auto";
  double min_radius_px = 3.0;
  double max_radius_px = 0.0;
  bool list_methods = false;
  std::string truth_path;
  bool allow_truncated = false;
  std::vector<std::string> images;
};

// Error against the renderer's truth: each located dot is matched to the nearest true dot
// of its view (by file name), within half the dot's radius.
struct TruthTally {
  int matched = 0, located = 0, truth_dots = 0;
  double sum_sq_projected = 0.0, sum_sq_centroid = 0.0, sum_sq_bias = 0.0;
  void add(const ViewTruth& view, const std::vector<LocateResult>& found) {
    located += static_cast<int>(found.size());
    truth_dots += static_cast<int>(view.dots.size());
    for (const LocateResult& r : found) {
      const RenderedDot* best = nullptr;
      double best_d = 0.5 * r.radius_px;
      for (const RenderedDot& d : view.dots) {
        const double dist = (d.region_centroid_px - r.center_px).norm();
        if (dist < best_d) {
          best_d = dist;
          best = &d;
        }
      }
      if (!best) continue;
      ++matched;
      sum_sq_projected += (r.center_px - best->projected_center_px).squaredNorm();
      sum_sq_centroid += (r.center_px - best->region_centroid_px).squaredNorm();
      sum_sq_bias += (best->region_centroid_px - best->projected_center_px).squaredNorm();
    }
  }
};

const ViewTruth* find_view(const RenderTruth& truth, const std::string& image_path) {
  const std::string name = std::filesystem::path(image_path).filename().string();
  for (const ViewTruth& v : truth.views)
    if (v.image == name) return &v;
  return nullptr;
}

int run_locate(const LocateArgs& args) {
  if (args.list_methods) {
    for (const auto& name : locator_names()) std::cout << name << "\n";
    return kExitOk;
  }
  if (args.images.empty()) {
    std::cerr << "error: locate needs at least one IMAGE (or --list-methods)\n";
    return kExitUsage;
  }
  const std::string method = args.method.empty() ? default_locator_name() : args.method;
  const auto locator = make_locator(method);
  if (!locator) {
    std::cerr << "error: --method: unknown method '" << method << "'; known:";
    for (const auto& n : locator_names()) std::cerr << " " << n;
    std::cerr << "\n";
    return kExitUsage;
  }
  DotCandidateOptions dot_options;
  dot_options.polarity = polarity_from(args.polarity);
  dot_options.min_radius_px = args.min_radius_px;
  dot_options.max_radius_px = args.max_radius_px;
  std::string why;
  if (!dot_options.IsValid(&why)) {
    std::cerr << "error: --min-radius/--max-radius: " << why << "\n";
    return kExitUsage;
  }

  std::optional<RenderTruth> truth;
  if (!args.truth_path.empty()) truth = read_truth(args.truth_path);
  TruthTally tally;

  int exit_code = kExitOk;
  ImageReadOptions read_options;
  read_options.allow_truncated = args.allow_truncated;
  std::printf("# image x y radius\n");
  for (const std::string& path : args.images) {
    GrayImage image;
    try {
      std::string warning;
      image = read_image(path, read_options, &warning);
      if (!warning.empty()) std::cerr << "warning: " << warning << "\n";
    } catch (const Error& e) {
      std::cerr << "error: " << e.what() << "\n";
      exit_code = kExitInputError;
      continue;
    }
    const DotCandidateResult candidates = find_dot_candidates(image, dot_options);
    std::map<LocateStatus, int> failures;
    int located = 0;
    std::vector<LocateResult> found;
    for (const DotCandidate& c : candidates.dots) {
      const LocateResult r = locator->locate(image, c.hint);
      if (!r.ok()) {
        ++failures[r.status];
        continue;
      }
      ++located;
      found.push_back(r);
      std::printf("%s %.6f %.6f %.4f\n", path.c_str(), r.center_px.x(), r.center_px.y(), r.radius_px);
    }
    if (truth) {
      if (const ViewTruth* view = find_view(*truth, path)) tally.add(*view, found);
      else std::cerr << path << ": not in the truth file " << args.truth_path << "\n";
    }
    if (!failures.empty() || candidates.dots.empty()) {
      std::cerr << path << ": " << located << " of " << candidates.dots.size() << " candidate dots located";
      for (const auto& [status, count] : failures) std::cerr << ", " << count << " " << to_string(status);
      if (!candidates.message.empty()) std::cerr << " (" << candidates.message << ")";
      std::cerr << "\n";
    }
  }
  std::fflush(stdout);
  if (truth && tally.matched > 0) {
    const double n = tally.matched;
    std::fprintf(stderr,
                 "truth (%s, method %s): %d of %d true dots located (%d located in all)\n"
                 "  RMS error against the dot region's centroid (the locator's own error): %.4f px\n"
                 "  RMS error against the projected 3-D centre (what calibration needs):   %.4f px\n"
                 "  RMS perspective bias, centroid minus projected centre (geometry):      %.4f px\n",
                 args.truth_path.c_str(), method.c_str(), tally.matched, tally.truth_dots, tally.located,
                 std::sqrt(tally.sum_sq_centroid / n), std::sqrt(tally.sum_sq_projected / n),
                 std::sqrt(tally.sum_sq_bias / n));
  }
  return exit_code;
}

}  // namespace

void add_locate_command(CLI::App& app, Runner* run) {
  auto args = std::make_shared<LocateArgs>();
  CLI::App* sub = app.add_subcommand("locate", "Find every dot in each image and print sub-pixel centres (vnlog)");
  sub->add_option("--method", args->method, "Centre locator (see --list-methods); default: the most accurate");
  sub->add_option("--polarity", args->polarity, "Dot polarity")->check(CLI::IsMember({"dark", "light", "auto"}));
  sub->add_option("--min-radius", args->min_radius_px, "Smallest dot radius in px")->check(CLI::Range(1.0, 1e5));
  sub->add_option("--max-radius", args->max_radius_px, "Largest dot radius in px (0: a quarter of the image)")
      ->check(CLI::Range(0.0, 1e5));
  sub->add_flag("--list-methods", args->list_methods, "Print the registered method names, one per line");
  sub->add_option("--truth", args->truth_path,
                  "Renderer truth.json: also print (on stderr) the centre error against the truth");
  sub->add_flag("--allow-truncated", args->allow_truncated, "Read truncated or corrupt images with a warning");
  sub->add_option("IMAGE", args->images, "Image files");
  sub->callback([run, args] { *run = [args] { return run_locate(*args); }; });
}

}  // namespace circlecal::app

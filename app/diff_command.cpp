// calib_circles diff A B [--region FILE.json] [--out DIR] [--json] [--step PX]: how
// differently two camera files project, with the implied rotation fitted (as
// mrcal-show-projection-diff does at infinity; projection_diff.hpp). A and B are each an
// OpenCV YAML (our camera.yaml) or an mrcal .cameramodel (camera_file.hpp).
#include "commands.hpp"
#include "pipeline.hpp"

#include <circlecal/calib_plots.hpp>
#include <circlecal/camera_file.hpp>
#include <circlecal/error.hpp>
#include <circlecal/projection_diff.hpp>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

namespace circlecal::app {
namespace {

std::vector<Eigen::Vector2d> read_region_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("cannot read region file '" + path + "': cannot open it");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw Error("region file '" + path + "': not valid JSON: " + e.what());
  }
  const nlohmann::json* list = &j;
  if (j.is_object()) {
    if (j.contains("observed_region_px")) list = &j["observed_region_px"];  // a report.json
    else if (j.contains("points")) list = &j["points"];
    else throw Error("region file '" + path + "': expected a list of [x, y], {\"points\": [...]} or a report.json "
                     "(with 'observed_region_px')");
  }
  if (!list->is_array()) throw Error("region file '" + path + "': the points must be a list of [x, y]");
  std::vector<Eigen::Vector2d> points;
  for (std::size_t i = 0; i < list->size(); ++i) {
    const nlohmann::json& p = (*list)[i];
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
      throw Error("region file '" + path + "': point " + std::to_string(i) + " is not [x, y] (two numbers)");
    points.emplace_back(p[0].get<double>(), p[1].get<double>());
  }
  if (convex_hull(points).size() < 3)
    throw Error("region file '" + path + "': the points (" + std::to_string(points.size()) +
                ") do not span an area (fewer than 3, or on a line)");
  return points;
}

std::vector<Eigen::Vector2d> whole_image(int width, int height) {
  return {{0.0, 0.0}, {width - 1.0, 0.0}, {width - 1.0, height - 1.0}, {0.0, height - 1.0}};
}

struct DiffArgs {
  std::string a, b;
  std::string region;
  std::string out;
  bool json = false;
  double step_px = 16.0;
};

int run_diff(const DiffArgs& args) {
  const CameraIntrinsics a = read_camera_file(args.a);
  const CameraIntrinsics b = read_camera_file(args.b);
  if (a.width != b.width || a.height != b.height)
    throw Error("cameras '" + args.a + "' (" + std::to_string(a.width) + "x" + std::to_string(a.height) + ") and '" +
                args.b + "' (" + std::to_string(b.width) + "x" + std::to_string(b.height) +
                ") have different image sizes");
  const std::vector<Eigen::Vector2d> region =
      args.region.empty() ? whole_image(a.width, a.height) : read_region_json(args.region);
  ProjectionDiffOptions options;
  options.grid_step_px = args.step_px;
  const ProjectionDiffResult d = projection_difference(a, b, region, options);
  if (d.count == 0) throw Error("no pixel of the region unprojects through both cameras: nothing to compare");
  if (!args.out.empty()) {
    OutputSet set;
    set.make_directory(args.out, "--out");
    const std::string target = (std::filesystem::path(args.out) / "diff.png").string();
    plot_heat_map(set.stage(target), a.width, a.height, d.samples_px, d.diff_px, args.step_px,
                  "projection difference (implied rotation fitted), px", convex_hull(region));
    set.commit();
  }
  if (args.json) {
    nlohmann::json j;
    j["rms_px"] = d.rms_px;
    j["max_px"] = d.max_px;
    j["samples"] = d.count;
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("projection difference %s vs %s over %s: RMS %.4f px, max %.4f px (%d samples every %g px; implied "
                "rotation %.4g mrad fitted)\n",
                args.a.c_str(), args.b.c_str(), args.region.empty() ? "the whole image" : args.region.c_str(), d.rms_px,
                d.max_px, d.count, args.step_px,
                1e3 * Eigen::AngleAxisd(d.b_from_a).angle());
    if (!args.out.empty()) std::printf("  wrote %s/diff.png\n", args.out.c_str());
  }
  return kExitOk;
}

}  // namespace

void add_diff_command(CLI::App& app, Runner* run) {
  auto args = std::make_shared<DiffArgs>();
  CLI::App* sub = app.add_subcommand("diff", "Projection difference of two camera files (implied rotation fitted)");
  sub->add_option("A", args->a, "Camera file: OpenCV YAML (camera.yaml) or mrcal .cameramodel")->required();
  sub->add_option("B", args->b, "Camera file: OpenCV YAML (camera.yaml) or mrcal .cameramodel")->required();
  sub->add_option("--region", args->region,
                  "JSON: a list of [x, y] pixels, {\"points\": [...]}, or a report.json; the region is their convex "
                  "hull (default: the whole image)");
  sub->add_option("--out", args->out, "Directory for the heat map diff.png");
  sub->add_flag("--json", args->json, "Print {\"rms_px\": ..., \"max_px\": ..., \"samples\": ...} only");
  sub->add_option("--step", args->step_px, "Sample spacing in pixels (default 16)")->check(CLI::Range(1.0, 4096.0));
  sub->callback([run, args] { *run = [args] { return run_diff(*args); }; });
}

}  // namespace circlecal::app

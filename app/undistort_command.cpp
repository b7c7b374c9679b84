// calib_circles undistort --camera FILE IMAGE... --out DIR [--alpha A] [--maps]: each image
// remapped to the ideal pinhole camera (undistort.hpp), into DIR under its own name and
// format, with camera_undistorted.yaml (the pinhole camera of the new images) and, with
// --maps, map_x.tiff / map_y.tiff. All files appear together or not at all.
#include "commands.hpp"
#include "interrupt.hpp"
#include "pipeline.hpp"

#include <circlecal/camera_file.hpp>
#include <circlecal/error.hpp>
#include <circlecal/undistort.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>

namespace circlecal::app {
namespace {

namespace fs = std::filesystem;

struct UndistortArgs {
  std::string camera;
  std::vector<std::string> images;
  std::string out;
  double alpha = 0.0;
  bool maps = false;
};

// The path's identity for collision checks: canonical where it exists.
std::string identity(const fs::path& p) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return (ec ? fs::absolute(p) : c).lexically_normal().string();
}

int run_undistort(const UndistortArgs& a) {
  install_interrupt_handler();
  UndistortOptions options;
  options.alpha = a.alpha;
  std::string why;
  if (!options.IsValid(&why)) {
    std::cerr << "error: --alpha: " << why << "\n";
    return kExitUsage;
  }
  // Every output's name, checked before anything is read or written: none may be an input,
  // and no two may be the same file.
  const fs::path out(a.out);
  std::vector<std::pair<std::string, std::string>> jobs;  // input, target
  std::map<std::string, std::string> targets;             // identity -> what writes it
  std::map<std::string, std::string> inputs;
  inputs[identity(a.camera)] = a.camera;
  for (const std::string& image : a.images) inputs[identity(image)] = image;
  auto claim = [&](const fs::path& target, const std::string& what) {
    const std::string id = identity(target);
    if (inputs.count(id))
      throw Error("output '" + target.string() + "' (" + what + ") would overwrite the input '" + inputs[id] +
                  "'; choose another --out");
    if (targets.count(id))
      throw Error("output '" + target.string() + "' would be written twice (" + targets[id] + " and " + what +
                  "); images with the same file name need separate runs");
    targets[id] = what;
  };
  for (const std::string& image : a.images) {
    const fs::path name = fs::path(image).filename();
    if (name.empty() || name.extension().empty())
      throw Error("cannot undistort '" + image + "': expected an image file name with an extension");
    jobs.emplace_back(image, (out / name).string());
    claim(out / name, "from '" + image + "'");
  }
  const fs::path camera_out = out / "camera_undistorted.yaml";
  claim(camera_out, "the undistorted camera");
  if (a.maps) {
    claim(out / "map_x.tiff", "--maps");
    claim(out / "map_y.tiff", "--maps");
  }

  const CameraIntrinsics camera = read_camera_file(a.camera);
  const UndistortResult maps = undistort_maps(camera, options);
  if (!maps.ok()) throw Error("camera file '" + a.camera + "': " + maps.message);
  throw_if_interrupted();

  OutputSet set;
  set.make_directory(a.out, "'--out'");
  for (const auto& [input, target] : jobs) {
    undistort_image_file(input, set.stage(target), maps.maps, fs::path(target).extension().string());
    throw_if_interrupted();
  }
  write_undistorted_camera(set.stage(camera_out.string()), maps.maps, a.alpha);
  if (a.maps)
    write_undistort_maps(set.stage((out / "map_x.tiff").string()), set.stage((out / "map_y.tiff").string()), maps.maps);
  set.commit();

  const std::vector<double>& k = maps.maps.undistorted.params;
  std::printf("undistorted %zu image%s (%s, %dx%d) into %s: pinhole fx %.3f fy %.3f cx %.3f cy %.3f (alpha %g)%s\n",
              jobs.size(), jobs.size() == 1 ? "" : "s", to_string(camera.model), camera.width, camera.height,
              a.out.c_str(), k[0], k[1], k[2], k[3], a.alpha, a.maps ? "; maps: map_x.tiff, map_y.tiff" : "");
  if (maps.maps.failed_border_samples > 0)
    std::printf("  note: %d of %d border pixels do not unproject (beyond the lens model's invertible range) and were "
                "left out of the new camera matrix\n",
                maps.maps.failed_border_samples, maps.maps.border_samples);
  return kExitOk;
}

}  // namespace

void add_undistort_command(CLI::App& app, Runner* run) {
  auto a = std::make_shared<UndistortArgs>();
  CLI::App* sub = app.add_subcommand("undistort", "Remap images to the ideal pinhole camera of a calibrated lens");
  sub->add_option("--camera", a->camera, "camera.yaml, camera_info.yaml (ROS) or .cameramodel (mrcal)")->required();
  sub->add_option("--out", a->out, "Output directory (images keep their names and formats)")->required();
  sub->add_option("--alpha", a->alpha,
                  "0: only valid pixels (default); 1: every source pixel (as cv::getOptimalNewCameraMatrix)")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_flag("--maps", a->maps, "Also write the remap tables map_x.tiff, map_y.tiff (32-bit float)");
  sub->add_option("images", a->images, "Images taken with the camera")->required();
  sub->callback([run, a] { *run = [a] { return run_undistort(*a); }; });
}

}  // namespace circlecal::app

// calib_circles render: ground-truth images from the exact renderer.
//   render disk  one disk, for locator studies;
//   render grid  perspective views of a circle grid through a distorting camera, with
//                truth.json (true camera, poses, true centres) beside the images;
//   render rig   the same board poses seen by every camera of a rig, one folder per
//                camera, the rig's truth.json and a ready-to-run rig.yaml (docs/rigs.md).
#include "commands.hpp"
#include "progress.hpp"

#include <circlecal/atomic_file.hpp>
#include <circlecal/config.hpp>
#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/synth.hpp>
#include <circlecal/target_formats.hpp>
#include <circlecal/truth.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

namespace circlecal::app {
namespace {

struct CommonArgs {
  std::string size = "";
  double snr_db = std::numeric_limits<double>::infinity();
  int bits = 8;
  double blur_sigma_px = 0.0;
  std::uint64_t seed = 1;
};

bool parse_size(const std::string& text, int* w, int* h) {
  char x = 0;
  std::istringstream in(text);
  if (!(in >> *w >> x >> *h) || x != 'x' || !in.eof()) return false;
  return *w >= 1 && *h >= 1 && *w <= 20000 && *h <= 20000;
}

std::vector<double> parse_list(const std::string& text) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      std::size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw Error("");
    } catch (...) {
      throw Error("'" + text + "' is not a comma-separated list of numbers");
    }
  }
  return out;
}

SampleDepth depth_from_bits(int bits) { return bits == 16 ? SampleDepth::u16 : SampleDepth::u8; }

struct DiskArgs : CommonArgs {
  std::string out;
  std::string center = "";
  double radius_px = 20.0;
  double dot_grey = 50.0;
  double background_grey = 150.0;
};

int run_disk(const DiskArgs& a) {
  DiskRenderOptions o;
  if (a.size.empty()) {
    o.width = o.height = static_cast<int>(std::ceil(2.0 * a.radius_px + 24.0));
  } else if (!parse_size(a.size, &o.width, &o.height)) {
    std::cerr << "error: --size: expected WxH between 1x1 and 20000x20000, got '" << a.size << "'\n";
    return kExitUsage;
  }
  o.center_px = {0.5 * (o.width - 1), 0.5 * (o.height - 1)};
  if (!a.center.empty()) {
    const auto c = parse_list(a.center);
    if (c.size() != 2) throw Error("--center: expected X,Y");
    o.center_px = {c[0], c[1]};
  }
  o.radius_px = a.radius_px;
  o.dot_grey = a.dot_grey;
  o.background_grey = a.background_grey;
  o.blur_sigma_px = a.blur_sigma_px;
  o.noise.snr_db = a.snr_db;
  o.noise.seed = a.seed;
  o.depth = depth_from_bits(a.bits);
  write_png(a.out, render_disk(o), o.depth);
  std::printf("# image x y radius\n%s %.9f %.9f %.9f\n", a.out.c_str(), o.center_px.x(), o.center_px.y(),
              o.radius_px);
  return kExitOk;
}

struct GridArgs : CommonArgs {
  std::string out;
  std::string grid = "symmetric:9x7";
  double spacing_m = 0.02;
  double radius_m = 0.006;
  std::string model = "opencv5";
  std::string camera = "";
  int views = 12;
  double max_tilt_deg = 45.0;
  std::string fill = "0.45,0.85";
  std::string polarity = "dark";
  PhotometricOptions photometric;  // --vignetting ... --jpeg-quality
  std::string gradient = "";       // FRACTION[,ANGLE_DEG]
};

// What `render grid` and `render rig` share: the grid, the (first) camera, the poses'
// sampling and the rendering options, from the arguments. Returns kExitOk, or prints the
// problem and returns kExitUsage.
struct GridSetup {
  GridSpec grid;
  CameraIntrinsics camera;
  PoseSamplingOptions poses;
  ViewRenderOptions render;
};

int setup_grid(const GridArgs& a, GridSetup* out) {
  std::string why;
  const auto pattern = parse_grid_notation(a.grid, &why);
  if (!pattern) {
    std::cerr << "error: --grid: " << why << "\n";
    return kExitUsage;
  }
  out->grid = GridSpec{*pattern, a.spacing_m, a.radius_m};
  if (!out->grid.IsValid(&why)) {
    std::cerr << "error: --grid/--spacing-m/--radius-m: " << why << "\n";
    return kExitUsage;
  }
  CameraIntrinsics& cam = out->camera;
  const auto model = camera_model_from_string(a.model);
  if (!model) {
    std::cerr << "error: --model: unknown camera model '" << a.model << "'\n";
    return kExitUsage;
  }
  cam.model = *model;
  if (a.size.empty()) {
    cam.width = 1280;
    cam.height = 1024;
  } else if (!parse_size(a.size, &cam.width, &cam.height)) {
    std::cerr << "error: --size: expected WxH, got '" << a.size << "'\n";
    return kExitUsage;
  }
  if (a.camera.empty()) {
    cam.params = {0.9 * cam.width, 0.9 * cam.width, 0.5 * (cam.width - 1), 0.5 * (cam.height - 1)};
    const std::vector<double> dist = {-0.25, 0.08, 0.0005, -0.0003, -0.01, 0.0, 0.0, 0.0};
    for (int i = 4; i < num_params(cam.model); ++i) cam.params.push_back(dist[static_cast<std::size_t>(i - 4)]);
  } else {
    cam.params = parse_list(a.camera);
  }
  if (!cam.IsValid(&why)) {
    std::cerr << "error: --camera: " << why << "\n";
    return kExitUsage;
  }
  if (a.views < 1 || a.views > 1000) {
    std::cerr << "error: --views: must be 1..1000\n";
    return kExitUsage;
  }

  PhotometricOptions photometric = a.photometric;
  if (!a.gradient.empty()) {
    std::vector<double> g;
    try {
      g = parse_list(a.gradient);
    } catch (const Error&) {
    }
    if (g.empty() || g.size() > 2) {
      std::cerr << "error: --gradient: expected FRACTION[,ANGLE_DEG], got '" << a.gradient << "'\n";
      return kExitUsage;
    }
    photometric.gradient = g[0];
    if (g.size() == 2) photometric.gradient_angle_deg = g[1];
  }
  photometric.texture_seed = a.seed;
  if (!photometric.IsValid(&why)) {
    std::cerr << "error: photometric options: " << why << "\n";
    return kExitUsage;
  }

  PoseSamplingOptions& po = out->poses;
  po.count = a.views;
  po.max_tilt_deg = a.max_tilt_deg;
  const auto fill = parse_list(a.fill);
  if (fill.size() != 2 || !(fill[0] > 0.0 && fill[0] < fill[1] && fill[1] <= 1.0)) {
    std::cerr << "error: --fill: expected MIN,MAX with 0 < MIN < MAX <= 1, got '" << a.fill << "'\n";
    return kExitUsage;
  }
  po.min_fill = fill[0];
  po.max_fill = fill[1];
  po.seed = a.seed;

  ViewRenderOptions& ro = out->render;
  if (a.polarity == "light") std::swap(ro.dot_grey, ro.board_grey);
  ro.blur_sigma_px = a.blur_sigma_px;
  ro.noise.snr_db = a.snr_db;
  ro.depth = depth_from_bits(a.bits);
  ro.photometric = photometric;
  return kExitOk;
}

// The truth's rendering settings (camera and views left empty).
RenderTruth truth_settings(const GridArgs& a, const GridSetup& setup) {
  RenderTruth truth;
  truth.camera = setup.camera;
  truth.grid = setup.grid;
  truth.polarity = a.polarity == "light" ? Polarity::light : Polarity::dark;
  truth.blur_sigma_px = a.blur_sigma_px;
  truth.snr_db = a.snr_db;
  truth.photometric = setup.render.photometric;
  return truth;
}

int run_grid(const GridArgs& a) {
  GridSetup setup;
  if (const int rc = setup_grid(a, &setup); rc != kExitOk) return rc;
  const CameraIntrinsics& cam = setup.camera;
  const GridSpec& grid = setup.grid;
  ViewRenderOptions ro = setup.render;
  const std::vector<Pose> poses = sample_board_poses(cam, grid, setup.poses);
  if (poses.empty()) throw Error("no board pose keeps the whole grid in frame; use a smaller grid or tilt");

  std::filesystem::create_directories(a.out);
  RenderTruth truth = truth_settings(a, setup);
  const auto progress = progress_bar_on_terminal("render");
  for (std::size_t i = 0; i < poses.size(); ++i) {
    ro.noise.seed = a.seed * 1000003ULL + i;
    RenderedView view = render_grid_view(cam, poses[i], grid, ro);
    if (view.dots.empty()) continue;
    char name[64];
    std::snprintf(name, sizeof name, "view_%02zu.png", i);
    write_png((std::filesystem::path(a.out) / name).string(), view.image, ro.depth);
    truth.views.push_back({name, poses[i], view.dots});
    if (progress) progress(static_cast<int>(i + 1), static_cast<int>(poses.size()));
  }
  const std::string truth_path = (std::filesystem::path(a.out) / "truth.json").string();
  write_truth(truth_path, truth);
  std::printf("rendered %zu views of %s into %s (truth: %s)\n", truth.views.size(), a.grid.c_str(), a.out.c_str(),
              truth_path.c_str());
  return kExitOk;
}

// render rig: the same board poses seen by every camera of a rig (docs/rigs.md).
struct RigArgs : GridArgs {
  std::string names = "left,right";
  double baseline_m = 0.1;
  double toe_in_deg = 3.0;
  int lone_views = 2;
};

// Whether every dot of the grid, rim included, projects margin_px inside the image.
bool whole_grid_in_view(const CameraIntrinsics& cam, const Pose& cam_from_board, const GridSpec& grid, double margin_px) {
  const double r = grid.radius_m;
  const Eigen::Vector3d rim[] = {{0, 0, 0}, {r, 0, 0}, {-r, 0, 0}, {0, r, 0}, {0, -r, 0}};
  for (const Eigen::Vector3d& c : grid_object_points(grid))
    for (const Eigen::Vector3d& d : rim) {
      const auto uv = project(cam, transform(cam_from_board, c + d));
      if (!uv || uv->x() < margin_px || uv->y() < margin_px || uv->x() > cam.width - 1 - margin_px ||
          uv->y() > cam.height - 1 - margin_px)
        return false;
    }
  return true;
}

// The shortest of %.15g .. %.17g that reads back as v.
std::string number(double v) {
  char buf[40];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

int run_rig(const RigArgs& a) {
  GridSetup setup;
  if (const int rc = setup_grid(a, &setup); rc != kExitOk) return rc;
  const GridSpec& grid = setup.grid;
  std::vector<std::string> names;
  {
    std::stringstream in(a.names);
    for (std::string n; std::getline(in, n, ',');) names.push_back(n);
  }
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (!is_usable_camera_name(names[i]) || std::find(names.begin(), names.begin() + i, names[i]) != names.begin() + i) {
      std::cerr << "error: --names: expected unique names usable in file names (letters, digits, '_', '-', '.'), got '"
                << a.names << "'\n";
      return kExitUsage;
    }
  }
  if (names.size() < 2) {
    std::cerr << "error: --names: a rig has at least 2 cameras, got '" << a.names << "'\n";
    return kExitUsage;
  }
  if (a.lone_views < 0 || a.lone_views >= a.views) {
    std::cerr << "error: --lone-views: expected 0 .. --views - 1, got " << a.lone_views << "\n";
    return kExitUsage;
  }
  // Camera i sits i baselines along camera 0's +x, turned by i toe-in angles about its y
  // axis (towards camera 0 for a positive angle); each has its own lens unless --camera.
  const std::size_t n = names.size();
  std::vector<CameraIntrinsics> cameras(n, setup.camera);
  std::vector<Pose> cam_from_ref(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double k = static_cast<double>(i);
    if (a.camera.empty()) {
      std::vector<double>& p = cameras[i].params;
      p[0] *= 1.0 + 0.03 * k;
      p[1] *= 1.0 + 0.03 * k;
      p[2] += 5.0 * k;
      p[3] -= 3.0 * k;
      for (std::size_t j = 4; j < p.size(); ++j) p[j] *= 1.0 - 0.1 * k;
    }
    const Eigen::Vector3d rot(0.0, k * a.toe_in_deg * M_PI / 180.0, 0.0);
    cam_from_ref[i] = {rot, Eigen::Vector3d::Zero() - rotation_matrix(rot) * Eigen::Vector3d(k * a.baseline_m, 0.0, 0.0)};
  }

  // Board poses sampled for camera 0 (the reference), kept in sampled order: views -
  // lone_views that every camera sees whole, lone_views that some camera does not.
  PoseSamplingOptions po = setup.poses;
  po.count = 20 * a.views;
  const std::vector<Pose> candidates = sample_board_poses(cameras[0], grid, po);
  const int want_shared = a.views - a.lone_views;
  int shared = 0, lone = 0;
  std::vector<Pose> ref_from_board;
  for (const Pose& pose : candidates) {
    bool all = true;
    for (std::size_t i = 1; i < n && all; ++i)
      all = whole_grid_in_view(cameras[i], compose(cam_from_ref[i], pose), grid, po.border_margin_px);
    if (all && shared < want_shared) ++shared, ref_from_board.push_back(pose);
    else if (!all && lone < a.lone_views) ++lone, ref_from_board.push_back(pose);
  }
  if (shared < want_shared)
    throw Error("only " + std::to_string(shared) + " of " + std::to_string(candidates.size()) +
                " sampled board poses keep the whole grid in view of every camera, " + std::to_string(want_shared) +
                " wanted; use a smaller --baseline-m, --fill or grid");

  const std::filesystem::path out(a.out);
  RigTruth truth;
  truth.ref_from_board = ref_from_board;
  ViewRenderOptions ro = setup.render;
  const auto progress = progress_bar_on_terminal("render");
  for (std::size_t i = 0; i < n; ++i) {
    std::filesystem::create_directories(out / names[i]);
    RigCameraTruth cam;
    cam.name = names[i];
    cam.cam_from_ref = cam_from_ref[i];
    cam.truth = truth_settings(a, setup);
    cam.truth.camera = cameras[i];
    RenderTruth own = cam.truth;  // the camera's folder's truth.json: images relative to it
    for (std::size_t k = 0; k < ref_from_board.size(); ++k) {
      const Pose pose = compose(cam_from_ref[i], ref_from_board[k]);
      ro.noise.seed = a.seed * 1000003ULL + k * 131ULL + i;
      RenderedView view = render_grid_view(cameras[i], pose, grid, ro);
      if (view.dots.empty()) continue;  // the board is behind this camera: no image
      char file[96];
      std::snprintf(file, sizeof file, "%s_%02zu.png", names[i].c_str(), k);
      write_png((out / names[i] / file).string(), view.image, ro.depth);
      cam.truth.views.push_back({names[i] + "/" + file, pose, view.dots});
      cam.instants.push_back(static_cast<int>(k));
      own.views.push_back({file, pose, view.dots});
      if (progress) progress(static_cast<int>(i * ref_from_board.size() + k + 1), static_cast<int>(n * ref_from_board.size()));
    }
    write_truth((out / names[i] / "truth.json").string(), own);
    truth.cameras.push_back(std::move(cam));
  }
  const std::string truth_path = (out / "truth.json").string();
  write_rig_truth(truth_path, truth);

  std::string yaml = "# Written by calib_circles render rig: " + std::to_string(n) +
                     " cameras, the same board poses (docs/rigs.md). Calibrate with\n#   calib_circles calibrate "
                     "--config " + (out / "rig.yaml").string() + "\ncameras:\n";
  for (const std::string& name : names)
    yaml += "  - {name: " + name + ", images: \"" + name + "/*.png\", camera: {model: " + a.model + "}}\n";
  yaml += "pair_by: stem          # " + names[0] + "/" + names[0] + "_07.png pairs with " + names[1] + "/" + names[1] +
          "_07.png\n";
  yaml += "grid: {kind: " + std::string(to_string(grid.kind)) + ", cols: " + std::to_string(grid.cols) +
          ", rows: " + std::to_string(grid.rows) + ", spacing_m: " + number(grid.spacing_m) +
          ", radius_m: " + number(grid.radius_m) + "}\n";
  yaml += "polarity: " + a.polarity + "\noutput: calib\ntruth: truth.json      # the true cameras and extrinsics\n";
  write_file_atomically((out / "rig.yaml").string(), yaml);

  std::printf("rendered %zu instants of %s (%d seen whole by every camera) for cameras", ref_from_board.size(),
              a.grid.c_str(), shared);
  for (const RigCameraTruth& c : truth.cameras) std::printf(" %s (%zu images)", c.name.c_str(), c.truth.views.size());
  std::printf(" into %s (truth: %s, config: %s)\n", a.out.c_str(), truth_path.c_str(), (out / "rig.yaml").string().c_str());
  return kExitOk;
}

void add_common(CLI::App* sub, CommonArgs* a) {
  sub->add_option("--size", a->size, "Image size WxH in px");
  sub->add_option("--snr", a->snr_db, "SNR in dB, 20 lg(k/sigma) with k the grey difference; default: no noise")
      ->check(CLI::Range(-20.0, 200.0));
  sub->add_option("--bits", a->bits, "Output depth")->check(CLI::IsMember({8, 16}));
  sub->add_option("--blur", a->blur_sigma_px, "Gaussian PSF sigma in px")->check(CLI::Range(0.0, 50.0));
  sub->add_option("--seed", a->seed, "Noise / pose RNG seed");
}

// The options of `render grid`, also those of `render rig`.
void add_grid_options(CLI::App* sub, GridArgs* g) {
  add_common(sub, g);
  sub->add_option("--out", g->out, "Output directory")->required();
  sub->add_option("--grid", g->grid, "KIND:COLSxROWS, e.g. symmetric:9x7");
  sub->add_option("--spacing-m", g->spacing_m, "Dot spacing in m (grid.hpp)")->check(CLI::PositiveNumber);
  sub->add_option("--radius-m", g->radius_m, "Dot radius in m")->check(CLI::PositiveNumber);
  sub->add_option("--model", g->model, "Camera model: pinhole, opencv4, opencv5, opencv8, fisheye4");
  sub->add_option("--camera", g->camera, "Camera parameters fx,fy,cx,cy,dist... (default: a distorting lens)");
  sub->add_option("--views", g->views, "Number of views");
  sub->add_option("--max-tilt-deg", g->max_tilt_deg, "Largest board tilt")->check(CLI::Range(0.0, 80.0));
  sub->add_option("--fill", g->fill, "Board extent over the image's, as MIN,MAX (default 0.45,0.85; render rig: 0.3,0.6)");
  sub->add_option("--polarity", g->polarity, "dark dots on a light board, or light on dark")
      ->check(CLI::IsMember({"dark", "light"}));
  // Photometric stress (synth.hpp, PhotometricOptions): applied in the documented order,
  // all off by default; range-checked here and by PhotometricOptions::IsValid.
  PhotometricOptions& p = g->photometric;
  sub->add_option("--vignetting", p.vignetting,
                   "Radial vignetting: fraction darker at the image corners, quadratic in the radius [0, 1)")
      ->check(CLI::Range(0.0, 0.999));
  sub->add_option("--gradient", g->gradient,
                   "Light gradient FRACTION[,ANGLE_DEG]: fraction per dot diameter along a board direction, folded "
                   "between dots (synth.hpp)");
  sub->add_flag("--gradient-linear", [&p](std::int64_t) { p.gradient_folded = false; },
                 "The gradient as one straight ramp through the board's centre instead of folded between dots");
  sub->add_option("--gamma", p.gamma, "Gamma on normalised intensity, out = 255 (in/255)^G")
      ->check(CLI::Range(0.1, 10.0));
  sub->add_option("--gain", p.gain, "Gain before the sensor's clip at 255 (saturation)")->check(CLI::Range(0.01, 100.0));
  sub->add_option("--print-texture", p.print_texture,
                   "RMS relative amplitude of a smooth seeded reflectance texture on the board")
      ->check(CLI::Range(0.0, 0.3));
  sub->add_option("--defocus-radius", p.defocus_radius_px, "Pillbox (uniform disk) defocus PSF radius in px")
      ->check(CLI::Range(0.0, 50.0));
  sub->add_option("--jpeg-quality", p.jpeg_quality, "JPEG encode + decode at this quality (1..100) before the PNG")
      ->check(CLI::Range(1, 100));
}

}  // namespace

void add_render_command(CLI::App& app, Runner* run) {
  CLI::App* render = app.add_subcommand("render", "Render ground-truth images (exact area sampling)");
  render->require_subcommand(1);

  auto d = std::make_shared<DiskArgs>();
  CLI::App* disk = render->add_subcommand("disk", "One disk; prints its true centre as a vnlog");
  add_common(disk, d.get());
  disk->add_option("--out", d->out, "Output PNG")->required();
  disk->add_option("--center", d->center, "Centre X,Y in px (default: image centre)");
  disk->add_option("--radius", d->radius_px, "Radius in px")->check(CLI::Range(0.1, 5000.0));
  disk->add_option("--dot", d->dot_grey, "Dot grey (8-bit units)")->check(CLI::Range(0.0, 255.0));
  disk->add_option("--background", d->background_grey, "Background grey")->check(CLI::Range(0.0, 255.0));
  disk->callback([run, d] { *run = [d] { return run_disk(*d); }; });

  auto g = std::make_shared<GridArgs>();
  CLI::App* grid = render->add_subcommand("grid", "Perspective views of a circle grid, with truth.json");
  add_grid_options(grid, g.get());
  grid->callback([run, g] { *run = [g] { return run_grid(*g); }; });

  auto r = std::make_shared<RigArgs>();
  r->fill = "0.3,0.6";
  CLI::App* rig = render->add_subcommand(
      "rig", "The same board poses seen by a rig of cameras: NAME/NAME_II.png per camera, truth.json, rig.yaml");
  add_grid_options(rig, r.get());
  rig->add_option("--names", r->names, "Camera names, comma-separated; camera 0 is the reference (default left,right)");
  rig->add_option("--baseline-m", r->baseline_m, "Camera i sits i baselines along camera 0's +x axis, metres")
      ->check(CLI::Range(0.0, 100.0));
  rig->add_option("--toe-in-deg", r->toe_in_deg, "Camera i is turned by i times this about its y axis, towards camera 0")
      ->check(CLI::Range(-45.0, 45.0));
  rig->add_option("--lone-views", r->lone_views,
                  "Of the --views instants, how many some camera does not see whole (default 2)");
  rig->callback([run, r] { *run = [r] { return run_rig(*r); }; });
}

}  // namespace circlecal::app

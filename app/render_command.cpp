// calib_circles render: ground-truth images from the exact renderer.
//   render disk  one disk, for locator studies;
//   render grid  perspective views of a circle grid through a distorting camera, with
//                truth.json (true camera, poses, true centres) beside the images.
#include "commands.hpp"
#include "progress.hpp"

#include <circlecal/error.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/synth.hpp>
#include <circlecal/target_formats.hpp>
#include <circlecal/truth.hpp>

#include <cmath>
#include <cstdio>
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

int run_grid(const GridArgs& a) {
  std::string why;
  const auto pattern = parse_grid_notation(a.grid, &why);
  if (!pattern) {
    std::cerr << "error: --grid: " << why << "\n";
    return kExitUsage;
  }
  const std::optional<GridSpec> grid = GridSpec{*pattern, a.spacing_m, a.radius_m};
  if (!grid->IsValid(&why)) {
    std::cerr << "error: --grid/--spacing-m/--radius-m: " << why << "\n";
    return kExitUsage;
  }
  CameraIntrinsics cam;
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

  PoseSamplingOptions po;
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
  const std::vector<Pose> poses = sample_board_poses(cam, *grid, po);
  if (poses.empty()) throw Error("no board pose keeps the whole grid in frame; use a smaller grid or tilt");

  ViewRenderOptions ro;
  if (a.polarity == "light") std::swap(ro.dot_grey, ro.board_grey);
  ro.blur_sigma_px = a.blur_sigma_px;
  ro.noise.snr_db = a.snr_db;
  ro.depth = depth_from_bits(a.bits);
  ro.photometric = photometric;

  std::filesystem::create_directories(a.out);
  RenderTruth truth;
  truth.camera = cam;
  truth.grid = *grid;
  truth.polarity = a.polarity == "light" ? Polarity::light : Polarity::dark;
  truth.blur_sigma_px = a.blur_sigma_px;
  truth.snr_db = a.snr_db;
  truth.photometric = photometric;
  const auto progress = progress_bar_on_terminal("render");
  for (std::size_t i = 0; i < poses.size(); ++i) {
    ro.noise.seed = a.seed * 1000003ULL + i;
    RenderedView view = render_grid_view(cam, poses[i], *grid, ro);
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

void add_common(CLI::App* sub, CommonArgs* a) {
  sub->add_option("--size", a->size, "Image size WxH in px");
  sub->add_option("--snr", a->snr_db, "SNR in dB, 20 lg(k/sigma) with k the grey difference; default: no noise")
      ->check(CLI::Range(-20.0, 200.0));
  sub->add_option("--bits", a->bits, "Output depth")->check(CLI::IsMember({8, 16}));
  sub->add_option("--blur", a->blur_sigma_px, "Gaussian PSF sigma in px")->check(CLI::Range(0.0, 50.0));
  sub->add_option("--seed", a->seed, "Noise / pose RNG seed");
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
  add_common(grid, g.get());
  grid->add_option("--out", g->out, "Output directory")->required();
  grid->add_option("--grid", g->grid, "KIND:COLSxROWS, e.g. symmetric:9x7");
  grid->add_option("--spacing-m", g->spacing_m, "Dot spacing in m (grid.hpp)")->check(CLI::PositiveNumber);
  grid->add_option("--radius-m", g->radius_m, "Dot radius in m")->check(CLI::PositiveNumber);
  grid->add_option("--model", g->model, "Camera model: pinhole, opencv4, opencv5, opencv8, fisheye4");
  grid->add_option("--camera", g->camera, "Camera parameters fx,fy,cx,cy,dist... (default: a distorting lens)");
  grid->add_option("--views", g->views, "Number of views");
  grid->add_option("--max-tilt-deg", g->max_tilt_deg, "Largest board tilt")->check(CLI::Range(0.0, 80.0));
  grid->add_option("--fill", g->fill, "Board extent over the image's, as MIN,MAX (default 0.45,0.85)");
  grid->add_option("--polarity", g->polarity, "dark dots on a light board, or light on dark")
      ->check(CLI::IsMember({"dark", "light"}));
  // Photometric stress (synth.hpp, PhotometricOptions): applied in the documented order,
  // all off by default; range-checked here and by PhotometricOptions::IsValid.
  PhotometricOptions& p = g->photometric;
  grid->add_option("--vignetting", p.vignetting,
                   "Radial vignetting: fraction darker at the image corners, quadratic in the radius [0, 1)")
      ->check(CLI::Range(0.0, 0.999));
  grid->add_option("--gradient", g->gradient,
                   "Light gradient FRACTION[,ANGLE_DEG]: fraction per dot diameter along a board direction, folded "
                   "between dots (synth.hpp)");
  grid->add_flag("--gradient-linear", [&p](std::int64_t) { p.gradient_folded = false; },
                 "The gradient as one straight ramp through the board's centre instead of folded between dots");
  grid->add_option("--gamma", p.gamma, "Gamma on normalised intensity, out = 255 (in/255)^G")
      ->check(CLI::Range(0.1, 10.0));
  grid->add_option("--gain", p.gain, "Gain before the sensor's clip at 255 (saturation)")->check(CLI::Range(0.01, 100.0));
  grid->add_option("--print-texture", p.print_texture,
                   "RMS relative amplitude of a smooth seeded reflectance texture on the board")
      ->check(CLI::Range(0.0, 0.3));
  grid->add_option("--defocus-radius", p.defocus_radius_px, "Pillbox (uniform disk) defocus PSF radius in px")
      ->check(CLI::Range(0.0, 50.0));
  grid->add_option("--jpeg-quality", p.jpeg_quality, "JPEG encode + decode at this quality (1..100) before the PNG")
      ->check(CLI::Range(1, 100));
  grid->callback([run, g] { *run = [g] { return run_grid(*g); }; });
}

}  // namespace circlecal::app

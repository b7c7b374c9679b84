// bias_bench: what the bias model (circlecal/circle_image.hpp) buys, against ground truth.
//
// Each scene renders a set of views with the exact renderer (tilt up to 60 deg, strong
// radial distortion, dots from ~8 to ~60 px radius, both polarities, symmetric and
// asymmetric grids), then calibrates it four ways and measures the projection error
// against the TRUE camera over the observed region (projection_diff.hpp: RMS over the
// pixels inside the hull of the observed dots, implied rotation fitted):
//   floor:  the true projected centres plus Gaussian noise with the locator's measured
//           noise (its RMS error against the true centroids), bias model off: the best any
//           pipeline could do with this locator's noise;
//   none:   our detection (default locator), bias model off;
//   model:  our detection, bias model on;
//   opencv: cv::findCirclesGrid (blob detector sized for the dots) + cv::calibrateCamera,
//           same lens model, the peer in the same run.
// It also times calibrate() with the bias model on and off on the same detections.
// Usage: bias_bench [--out docs/bias_benchmark.md] [--views N] [--locator NAME] [--light affine|even|tied]

#include <circlecal/calibrate.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/projection_diff.hpp>
#include <circlecal/synth.hpp>

#include "bench_util.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>

#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace circlecal;
using bench::fmt;

struct Scene {
  std::string label;
  CameraIntrinsics camera;
  GridSpec grid;
  double max_tilt_deg;
  Polarity polarity;
  double min_fill, max_fill;
};

GridSpec grid(const char* size, double spacing_m, double radius_m) {
  GridSpec g{*parse_grid_size(size, nullptr)};
  g.spacing_m = spacing_m;
  g.radius_m = radius_m;
  return g;
}

struct Measured {
  std::vector<ViewObservation> located;    // our detection
  std::vector<ViewObservation> projected;  // true projected centres of the same views
  std::vector<std::vector<cv::Point2f>> opencv;
  std::vector<Eigen::Vector2d> region;     // all located points (the observed region)
  double locator_rms_px = 0.0;             // located vs true centroid, RMS of |error|
  double bias_rms_px = 0.0;                // true centroid vs projected centre
  int views = 0, found = 0, opencv_found = 0;
};

Measured render_and_detect(const Scene& s, int views, std::uint64_t seed, const std::string& locator,
                           const LocatorOptions& locator_options) {
  PoseSamplingOptions po = bench::scene_poses(s, views, seed);
  ViewRenderOptions ro;
  ro.blur_sigma_px = 0.6;
  ro.noise.snr_db = 45;
  ro.depth = SampleDepth::u8;
  if (s.polarity == Polarity::light) std::swap(ro.dot_grey, ro.board_grey);
  GridDetectOptions det;
  det.candidates.polarity = Polarity::automatic;
  std::string why;
  const GridLocators locators = make_grid_locators(locator, kDefaultFallbackLocator, locator_options, &why);
  if (!locators.locator) {
    std::fprintf(stderr, "bias_bench: %s\n", why.c_str());
    std::exit(2);
  }
  // OpenCV's blob detector, sized for these dots (its default maxArea of 5000 px^2 would
  // miss the big ones): a fair peer.
  const auto blob = bench::opencv_blob_detector(s.polarity);
  const int cv_flags = bench::opencv_grid_flags(s.grid.kind);

  Measured m;
  double loc_sq = 0.0, bias_sq = 0.0;
  int n = 0;
  std::uint64_t k = 0;
  for (const Pose& pose : sample_board_poses(s.camera, s.grid, po)) {
    ro.noise.seed = seed * 7919 + (k++);
    const RenderedView v = render_grid_view(s.camera, pose, s.grid, ro);
    if (v.dots.empty()) continue;
    ++m.views;
    const GridObservation obs = detect_grid(v.image, s.grid, det, *locators.locator, locators.fallback.get());
    std::vector<cv::Point2f> centers;
    if (cv::findCirclesGrid(bench::to_cv(v.image), cv::Size(s.grid.cols, s.grid.rows), centers, cv_flags, blob)) {
      m.opencv.push_back(centers);
      ++m.opencv_found;
    }
    if (!obs.found()) continue;
    ++m.found;
    ViewObservation proj;
    for (size_t i = 0; i < v.dots.size(); ++i) {
      // Our canonical order may start at another corner than the board's: the locator's
      // error is against the nearest true centroid.
      double best = 1e300;
      for (const RenderedDot& d : v.dots) best = std::min(best, (obs.points_px[i] - d.region_centroid_px).squaredNorm());
      loc_sq += best;
      bias_sq += (v.dots[i].region_centroid_px - v.dots[i].projected_center_px).squaredNorm();
      ++n;
      proj.points_px.push_back(v.dots[i].projected_center_px);
      m.region.push_back(obs.points_px[i]);
    }
    m.located.push_back({obs.points_px});
    m.projected.push_back(proj);
  }
  m.locator_rms_px = n ? std::sqrt(loc_sq / n) : 0.0;
  m.bias_rms_px = n ? std::sqrt(bias_sq / n) : 0.0;
  return m;
}

CameraIntrinsics opencv_calibrate(const Measured& m, const Scene& s, double* rms) {
  std::vector<std::vector<cv::Point3f>> object(m.opencv.size(), bench::opencv_object_points(s.grid));
  cv::Mat k, d;
  std::vector<cv::Mat> rv, tv;
  *rms = cv::calibrateCamera(object, m.opencv, cv::Size(s.camera.width, s.camera.height), k, d, rv, tv, 0,
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-14));
  return bench::opencv5_from_cv(k, d, s.camera.width, s.camera.height);
}

struct Row {
  std::string label;
  Measured m;
  double floor = 0, none = 0, model = 0, opencv = 0;
  double rms_none = 0, rms_model = 0, rms_opencv = 0;
  double t_none = 0, t_model = 0;
};

double truth_error(const CameraIntrinsics& est, const Scene& s, const Measured& m) {
  return projection_difference(est, s.camera, m.region).rms_px;
}

Row run_scene(const Scene& s, int views, const std::string& locator, const LocatorOptions& locator_options) {
  Row r;
  r.label = s.label;
  r.m = render_and_detect(s, views, 11, locator, locator_options);
  CalibrationOptions o;
  o.model = CameraModel::opencv5;
  // The floor: true projected centres with the locator's noise (per axis: RMS / sqrt 2),
  // its projection error averaged (RMS) over 5 noise draws: one draw alone scatters by ~30%.
  const int w = s.camera.width, h = s.camera.height;
  o.bias = BiasCorrection::none;  // true projected centres: the plain model
  double floor_sq = 0.0;
  int floor_n = 0;
  for (std::uint64_t draw = 0; draw < 5; ++draw) {
    std::mt19937_64 rng(5 + draw);
    std::normal_distribution<double> noise(0.0, r.m.locator_rms_px / std::sqrt(2.0));
    std::vector<ViewObservation> noisy = r.m.projected;
    for (auto& v : noisy)
      for (auto& p : v.points_px) {
        const double nx = noise(rng);
        const double ny = noise(rng);
        p += Eigen::Vector2d(nx, ny);
      }
    const CalibrationResult floor = calibrate(noisy, s.grid, w, h, o);
    if (!floor.ok()) continue;
    const double e = truth_error(floor.intrinsics, s, r.m);
    floor_sq += e * e;
    ++floor_n;
  }
  std::vector<double> tn, tm;
  CalibrationResult none, model;
  for (int rep = 0; rep < 3; ++rep) {
    double t0 = bench::now_s();
    o.bias = BiasCorrection::none;
    none = calibrate(r.m.located, s.grid, w, h, o);
    tn.push_back(bench::now_s() - t0);
    t0 = bench::now_s();
    o.bias = BiasCorrection::model;
    model = calibrate(r.m.located, s.grid, w, h, o);
    tm.push_back(bench::now_s() - t0);
  }
  r.t_none = bench::median(tn);
  r.t_model = bench::median(tm);
  const double nan = std::nan("");
  r.floor = floor_n > 0 ? std::sqrt(floor_sq / floor_n) : nan;
  r.none = none.ok() ? truth_error(none.intrinsics, s, r.m) : nan;
  r.model = model.ok() ? truth_error(model.intrinsics, s, r.m) : nan;
  r.rms_none = none.rms_reprojection_error_px;
  r.rms_model = model.rms_reprojection_error_px;
  r.opencv = r.m.opencv_found >= 3 ? truth_error(opencv_calibrate(r.m, s, &r.rms_opencv), s, r.m) : nan;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path;
  int views = 14;
  std::string locator = default_locator_name();
  LocatorOptions locator_options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out_path = argv[++i];
    else if (a == "--views" && i + 1 < argc) views = std::atoi(argv[++i]);
    else if (a == "--locator" && i + 1 < argc) locator = argv[++i];
    else if (a == "--light" && i + 1 < argc) {  // LocatorOptions::light
      const std::string l = argv[++i];
      if (l == "even") locator_options.light = LightModel::even;
      else if (l == "tied") locator_options.light = LightModel::tied;
      else if (l != "affine") {
        std::fprintf(stderr, "error: --light must be affine, even or tied\n");
        return 2;
      }
    }
    else {
      std::fprintf(stderr, "usage: bias_bench [--out FILE.md] [--views N] [--locator NAME] [--light affine|even|tied]\n");
      return 2;
    }
  }
  const CameraIntrinsics moderate = bench::centred_camera(1280, 960, 1000, {-0.12, 0.05, 0, 0, 0});
  const CameraIntrinsics strong = bench::centred_camera(1280, 960, 800, {-0.35, 0.14, 0.0008, -0.0005, -0.025});
  const std::vector<Scene> scenes = {
      {"symmetric 10x8, r ~ 8 px, dark, tilt <= 60, moderate lens", moderate, grid("symmetric:10x8", 0.025, 0.0035), 60,
       Polarity::dark, 0.4, 0.75},
      {"symmetric 10x8, r ~ 15-30 px, dark, tilt <= 60, strong lens", strong, grid("symmetric:10x8", 0.025, 0.008), 60,
       Polarity::dark, 0.4, 0.75},
      {"asymmetric 4x11, r ~ 20-40 px, light, tilt <= 60, strong lens", strong, grid("asymmetric:4x11", 0.035, 0.012),
       60, Polarity::light, 0.4, 0.75},
      {"symmetric 6x5, r ~ 30-60 px, light, tilt <= 45, moderate lens", moderate, grid("symmetric:6x5", 0.04, 0.016), 45,
       Polarity::light, 0.5, 0.85},
  };
  std::ostringstream md;
  auto both = [&](const std::string& s) {
    std::fputs(s.c_str(), stdout);
    std::fflush(stdout);
    md << s;
  };
  both("# Bias model benchmark (bench/bias_bench)\n\n"
       "Projection error against the true camera over the observed region, px RMS (projection_diff.hpp, implied "
       "rotation fitted). " + std::to_string(views) +
       " rendered views per scene, 1280x960, 8-bit, 45 dB, blur 0.6 px, opencv5. *floor*: true projected centres "
       "plus the locator's measured noise; *none* / *model*: our detection (locator " + locator + ") with the bias model off / on; "
       "*opencv*: findCirclesGrid + calibrateCamera on the same images. Reprojection RMS in brackets.\n\n");
  both("| scene | found (ours / opencv) | locator error | bias RMS | floor | none | model | opencv | model / floor | "
       "none / model | opencv / model | solve time model / none |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Scene& s : scenes) {
    const Row r = run_scene(s, views, locator, locator_options);
    both("| " + s.label + " | " + std::to_string(r.m.found) + "/" + std::to_string(r.m.views) + " / " +
         std::to_string(r.m.opencv_found) + "/" + std::to_string(r.m.views) + " | " + fmt(r.m.locator_rms_px, "%.4f") +
         " | " + fmt(r.m.bias_rms_px, "%.3f") + " | " + fmt(r.floor, "%.4f") + " | " + fmt(r.none, "%.4f") + " (" +
         fmt(r.rms_none, "%.3f") + ") | " + fmt(r.model, "%.4f") + " (" + fmt(r.rms_model, "%.3f") + ") | " +
         fmt(r.opencv, "%.4f") + " (" + fmt(r.rms_opencv, "%.3f") + ") | " + fmt(r.model / r.floor, "%.2f") + "x | " + fmt(r.none / r.model, "%.1f") +
         "x | " + fmt(r.opencv / r.model, "%.1f") + "x | " + fmt(r.t_model / r.t_none, "%.2f") + "x (" +
         fmt(1e3 * r.t_model, "%.0f") + " / " + fmt(1e3 * r.t_none, "%.0f") + " ms) |\n");
  }
  both("\nTargets (issue 5): model <= 2x floor; none / model >= 5x; opencv / model >= 5x; solve time model / none "
       "<= 3x.\n");
  return bench::write_report(out_path, md.str());
}

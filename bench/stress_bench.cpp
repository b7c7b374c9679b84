// stress_bench: every registered locator, and OpenCV, under photometric stress
// (synth.hpp, PhotometricOptions), against ground truth.
//
// Each scene renders one set of views (tilt up to 55 deg, a moderately distorting lens,
// 8-bit, 45 dB, blur 0.6 px) with one effect, or none (even light), or a combination. For
// each locator of locator_names() (new ones are picked up) it runs detect_grid on the
// same images and measures
//   centre error: RMS distance of the located centres from the true area centroids
//                 (RenderedDot::region_centroid_px; nearest one, as the detected order may
//                 start at another corner);
//   projection error: the calibration (bias model on) against the TRUE camera over the
//                 observed region (projection_diff.hpp, implied rotation fitted);
//   floor:        the MEDIAN over the noise draws of the same projection error for a
//                 calibration (bias model on) on the TRUE centroids of the same views plus
//                 Gaussian noise of the locator's own level (per axis: its centre error /
//                 sqrt 2, as bias_bench): what this much noise would cost if it were
//                 unbiased;
//   ratio:        projection error / floor. Near 1: the locator's error under this stress
//                 is noise-like; far above: it is systematic and the calibration absorbs it.
// OpenCV's findCirclesGrid (blob detector sized for the dots) + calibrateCamera on the same
// images is the peer (its floor as above, with the bias model: what its noise would cost us).
// Usage: stress_bench [--out docs/stress_benchmark.md] [--views N] [--draws N] [--image-draws N] [--quick]
//        [--only TEXT]   (only the scenes whose "target: stress" label contains TEXT)

#include <circlecal/calibrate.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/projection_diff.hpp>
#include <circlecal/synth.hpp>

#include "bench_util.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace circlecal;
using bench::fmt;

struct Target {
  std::string label;
  GridSpec grid;
  Polarity polarity;
  double min_fill, max_fill;
  // Greys before any stress (ViewRenderOptions' defaults unless set): a steep straight ramp
  // needs headroom, or the bright end clips at 255 and that, not the ramp, is measured.
  double dot_grey = ViewRenderOptions{}.dot_grey, board_grey = ViewRenderOptions{}.board_grey;
};

struct Effect {
  std::string label;
  PhotometricOptions photometric;
};

struct Scene {
  const Target* target;
  const Effect* effect;
};

struct RenderedSet {
  std::vector<RenderedView> views;
};

GridSpec grid(const char* size, double spacing_m, double radius_m) {
  GridSpec g{*parse_grid_size(size, nullptr)};
  g.spacing_m = spacing_m;
  g.radius_m = radius_m;
  return g;
}

// The scene's views; `noise_draw` changes the image noise (and texture) only, not the poses.
RenderedSet render_set(const CameraIntrinsics& camera, const Target& t, const Effect& e, int views,
                       std::uint64_t seed, std::uint64_t noise_draw) {
  PoseSamplingOptions po;
  po.count = views;
  po.max_tilt_deg = 55.0;
  po.min_fill = t.min_fill;
  po.max_fill = t.max_fill;
  po.seed = seed;
  ViewRenderOptions ro;
  ro.blur_sigma_px = 0.6;
  ro.noise.snr_db = 45;
  ro.depth = SampleDepth::u8;
  ro.photometric = e.photometric;
  ro.dot_grey = t.dot_grey;
  ro.board_grey = t.board_grey;
  if (t.polarity == Polarity::light) std::swap(ro.dot_grey, ro.board_grey);
  RenderedSet set;
  std::uint64_t k = 0;
  for (const Pose& pose : sample_board_poses(camera, t.grid, po)) {
    ro.noise.seed = seed * 7919 + k + noise_draw * 1000003;
    ro.photometric.texture_seed = seed * 104729 + k;
    ++k;
    RenderedView v = render_grid_view(camera, pose, t.grid, ro);
    if (!v.dots.empty()) set.views.push_back(std::move(v));
  }
  return set;
}

struct Row {
  std::string name;
  int found = 0, views = 0;
  double centre_rms_px = std::nan("");
  double projection_px = std::nan("");
  double floor_px = std::nan("");
  double floor_lo_px = std::nan(""), floor_hi_px = std::nan("");  // the draws' range
  double ratio() const { return projection_px / floor_px; }
};

double truth_error(const CameraIntrinsics& est, const CameraIntrinsics& truth, const std::vector<Eigen::Vector2d>& region) {
  return projection_difference(est, truth, region).rms_px;
}

CalibrationOptions calib_options() {
  CalibrationOptions o;
  o.model = CameraModel::opencv5;
  o.bias = BiasCorrection::model;
  o.compute_covariance = false;  // not needed here, and half the solve time
  return o;
}

// The floor: true centroids of the used views plus the measured noise level, bias model on;
// the median over the draws, and their range in *row.
void floor_error(const CameraIntrinsics& camera, const GridSpec& g, const std::vector<const RenderedView*>& used,
                 const std::vector<Eigen::Vector2d>& region, int draws, Row* row) {
  const double centre_rms_px = row->centre_rms_px;
  std::vector<double> errors;
  for (int draw = 0; draw < draws; ++draw) {
    std::mt19937_64 rng(1000 + static_cast<std::uint64_t>(draw));
    std::normal_distribution<double> noise(0.0, centre_rms_px / std::sqrt(2.0));
    std::vector<ViewObservation> noisy;
    for (const RenderedView* v : used) {
      ViewObservation o;
      for (const RenderedDot& d : v->dots) {
        const double nx = noise(rng), ny = noise(rng);  // in this order on every compiler
        o.points_px.push_back(d.region_centroid_px + Eigen::Vector2d(nx, ny));
      }
      noisy.push_back(std::move(o));
    }
    const CalibrationResult r = calibrate(noisy, g, camera.width, camera.height, calib_options());
    if (r.ok()) errors.push_back(truth_error(r.intrinsics, camera, region));
  }
  if (errors.empty()) return;
  row->floor_px = bench::median(errors);
  row->floor_lo_px = *std::min_element(errors.begin(), errors.end());
  row->floor_hi_px = *std::max_element(errors.begin(), errors.end());
}

Row run_locator(const CameraIntrinsics& camera, const Target& t, const RenderedSet& set, const std::string& locator,
                int draws) {
  Row row;
  row.name = locator;
  row.views = static_cast<int>(set.views.size());
  GridDetectOptions det;
  det.candidates.polarity = Polarity::automatic;
  det.order.allow_partial = false;  // complete grids: every locator on whole views
  const GridLocators loc = make_grid_locators(locator);
  std::vector<ViewObservation> located;
  std::vector<const RenderedView*> used;
  std::vector<Eigen::Vector2d> region;
  double sq = 0.0;
  int n = 0;
  for (const RenderedView& v : set.views) {
    const GridObservation obs = detect_grid(v.image, t.grid, det, *loc.locator, loc.fallback.get());
    if (!obs.found()) continue;
    std::vector<Eigen::Vector2d> truth;
    for (const RenderedDot& d : v.dots) truth.push_back(d.region_centroid_px);
    for (const Eigen::Vector2d& p : obs.points_px) {
      sq += bench::nearest_squared_error(p, truth);
      ++n;
      region.push_back(p);
    }
    located.push_back({obs.points_px});
    used.push_back(&v);
  }
  row.found = static_cast<int>(located.size());
  if (row.found < 3) return row;
  row.centre_rms_px = std::sqrt(sq / n);
  const CalibrationResult r = calibrate(located, t.grid, camera.width, camera.height, calib_options());
  if (r.ok()) row.projection_px = truth_error(r.intrinsics, camera, region);
  floor_error(camera, t.grid, used, region, draws, &row);
  return row;
}

Row run_opencv(const CameraIntrinsics& camera, const Target& t, const RenderedSet& set, int draws) {
  Row row;
  row.name = "opencv (findCirclesGrid + calibrateCamera)";
  row.views = static_cast<int>(set.views.size());
  // The blob detector sized for these dots (its default maxArea of 5000 px^2 would miss the
  // big ones): a fair peer, as in bias_bench.
  const auto blob = bench::opencv_blob_detector(t.polarity);
  const int flags = bench::opencv_grid_flags(t.grid.kind);
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<const RenderedView*> used;
  std::vector<Eigen::Vector2d> region;
  double sq = 0.0;
  int n = 0;
  for (const RenderedView& v : set.views) {
    std::vector<cv::Point2f> centers;
    if (!cv::findCirclesGrid(bench::to_cv(v.image), cv::Size(t.grid.cols, t.grid.rows), centers, flags, blob)) continue;
    std::vector<Eigen::Vector2d> truth;
    for (const RenderedDot& d : v.dots) truth.push_back(d.region_centroid_px);
    for (const cv::Point2f& c : centers) {
      const Eigen::Vector2d p(c.x, c.y);
      sq += bench::nearest_squared_error(p, truth);
      ++n;
      region.push_back(p);
    }
    image_points.push_back(centers);
    used.push_back(&v);
  }
  row.found = static_cast<int>(image_points.size());
  if (row.found < 3) return row;
  row.centre_rms_px = std::sqrt(sq / n);
  std::vector<std::vector<cv::Point3f>> object(image_points.size(), bench::opencv_object_points(t.grid));
  cv::Mat k, d;
  std::vector<cv::Mat> rv, tv;
  cv::calibrateCamera(object, image_points, cv::Size(camera.width, camera.height), k, d, rv, tv, 0,
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-14));
  const CameraIntrinsics est = bench::opencv5_from_cv(k, d, camera.width, camera.height);
  row.projection_px = truth_error(est, camera, region);
  floor_error(camera, t.grid, used, region, draws, &row);
  return row;
}

std::string num(double v, const char* f) { return std::isfinite(v) ? fmt(v, f) : std::string("—"); }
std::string times(double v) { return std::isfinite(v) ? fmt(v, "%.2f") + "x" : std::string("—"); }

}  // namespace

int main(int argc, char** argv) {
  std::string out_path;
  int views = 8;
  int draws = 8;
  int image_draws = 3;
  bool quick = false;
  std::string only;  // run only the scenes whose "target: stress" label contains this
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out_path = argv[++i];
    else if (a == "--views" && i + 1 < argc) views = std::atoi(argv[++i]);
    else if (a == "--draws" && i + 1 < argc) draws = std::atoi(argv[++i]);
    else if (a == "--image-draws" && i + 1 < argc) image_draws = std::atoi(argv[++i]);
    else if (a == "--quick") quick = true;
    else if (a == "--only" && i + 1 < argc) only = argv[++i];
    else {
      std::fprintf(stderr, "usage: stress_bench [--out FILE.md] [--views N] [--draws N] [--image-draws N] [--quick] [--only TEXT]\n");
      return 2;
    }
  }
  if (quick) {
    views = 4;
    draws = 3;
    image_draws = 1;
  }
  if (views < 3 || draws < 1 || image_draws < 1) {
    std::fprintf(stderr, "error: --views must be >= 3, --draws and --image-draws >= 1\n");
    return 2;
  }
  const CameraIntrinsics camera = bench::centred_camera(1280, 960, 1000, {-0.12, 0.05, 0, 0, 0});
  const Target medium{"symmetric 10x8, r ~ 15 px, dark dots", grid("symmetric:10x8", 0.025, 0.006), Polarity::dark,
                      0.4, 0.75};
  const Target big{"symmetric 6x5, r ~ 30-60 px, light dots", grid("symmetric:6x5", 0.04, 0.016), Polarity::light, 0.5,
                   0.85};
  // Like the large-dot photographs of issue 10: a 4x3 board of dots 60-130 px across.
  // Greys 25 / 140: the ramp (1 +- 0.65 over the board) stays below 255.
  const Target board4x3{"symmetric 4x3, r ~ 30-65 px, dark dots", grid("symmetric:4x3", 0.05, 0.015), Polarity::dark,
                        0.45, 0.8, 25.0, 140.0};

  // BoofCV's hexagonal target (dots 1.0 across, 1.2 apart): neighbours a sixth of the
  // spacing away, whose rims lie in every dot's fit disc (docs/locators.md, "Close-packed dots").
  const Target hex{"hexagonal 12x28, close-packed as BoofCV's (dots 1.0 across, 1.2 apart), r ~ 8-12 px, dark dots",
                   grid("hexagonal:12x28", 0.012, 0.005), Polarity::dark, 0.3, 0.5};

  auto effect = [](const std::string& label, auto set) {
    Effect e{label, {}};
    set(e.photometric);
    return e;
  };
  const std::vector<Effect> effects = {
      effect("even light", [](PhotometricOptions&) {}),
      effect("vignetting 25%", [](PhotometricOptions& p) { p.vignetting = 0.25; }),
      effect("gradient 20% per dot diameter", [](PhotometricOptions& p) { p.gradient = 0.2; }),
      effect("vignetting 25% + gradient 20%", [](PhotometricOptions& p) {
        p.vignetting = 0.25;
        p.gradient = 0.2;
      }),
      effect("gamma 0.45", [](PhotometricOptions& p) { p.gamma = 0.45; }),
      effect("JPEG 75", [](PhotometricOptions& p) { p.jpeg_quality = 75; }),
      effect("JPEG 95", [](PhotometricOptions& p) { p.jpeg_quality = 95; }),
      effect("pillbox defocus r = 2 px", [](PhotometricOptions& p) { p.defocus_radius_px = 2.0; }),
      effect("saturation: gain 1.5, clipped", [](PhotometricOptions& p) { p.gain = 1.5; }),
      effect("print texture 3%", [](PhotometricOptions& p) { p.print_texture = 0.03; }),
      effect("real light: vignetting 25% + gradient 20% + gamma 0.45 + JPEG 95 + defocus 1 px",
             [](PhotometricOptions& p) {
               p.vignetting = 0.25;
               p.gradient = 0.2;
               p.gamma = 0.45;
               p.jpeg_quality = 95;
               p.defocus_radius_px = 1.0;
             }),
  };
  // A straight (unfolded) ramp: physical light, possible on a board only a few dots across.
  const std::vector<Effect> linear_effects = {
      effects[0],
      effects[1],
      effect("linear gradient 20% per dot diameter", [](PhotometricOptions& p) {
        p.gradient = 0.2;
        p.gradient_folded = false;
      }),
      effect("vignetting 25% + linear gradient 20%", [](PhotometricOptions& p) {
        p.vignetting = 0.25;
        p.gradient = 0.2;
        p.gradient_folded = false;
      }),
      effect("real light, linear: vignetting 25% + gradient 20% + gamma 0.45 + JPEG 95 + defocus 1 px",
             [](PhotometricOptions& p) {
               p.vignetting = 0.25;
               p.gradient = 0.2;
               p.gradient_folded = false;
               p.gamma = 0.45;
               p.jpeg_quality = 95;
               p.defocus_radius_px = 1.0;
             }),
  };
  // Medium dots under every effect; big dots under the uneven-light ones; the 4x3 board
  // under straight ramps; the close-packed hexagonal board under even and real light.
  std::vector<Scene> scenes;
  for (const Effect& e : effects) scenes.push_back({&medium, &e});
  if (!quick) {
    for (const Effect& e : effects)
      if (e.label == "even light" || e.photometric.vignetting > 0.0 || e.photometric.gradient > 0.0)
        scenes.push_back({&big, &e});
    for (const Effect& e : linear_effects) scenes.push_back({&board4x3, &e});
    scenes.push_back({&hex, &effects.front()});  // even light
    scenes.push_back({&hex, &effects.back()});   // real light
  }
  if (!only.empty())
    scenes.erase(std::remove_if(scenes.begin(), scenes.end(),
                                [&](const Scene& sc) {
                                  return (sc.target->label + ": " + sc.effect->label).find(only) == std::string::npos;
                                }),
                 scenes.end());

  const std::vector<std::string> locators = locator_names();
  const std::string def = default_locator_name();
  std::ostringstream md;
  auto both = [&](const std::string& s) {
    std::fputs(s.c_str(), stdout);
    std::fflush(stdout);
    md << s;
  };
  both("# Photometric stress benchmark (bench/stress_bench)\n\n"
       "Each scene: " + std::to_string(views) +
       " rendered views, 1280x960, 8-bit, 45 dB, Gaussian blur 0.6 px, tilt <= 55 deg, opencv5 lens "
       "(f 1000, k1 -0.12, k2 0.05), plus the scene's photometric stress (synth.hpp, PhotometricOptions; the gradient "
       "is folded between dots, each dot sees the full slope, unless marked linear: one straight ramp through the board centre). *centre err*: RMS distance of the located centres from "
       "the true area centroids, px. *proj err*: the calibration (bias model on) against the true camera over the "
       "observed region, px RMS (projection_diff.hpp). *floor*: the median over " + std::to_string(draws) +
       " noise draws of the same for a calibration on the true centroids plus the locator's own noise level. "
       "*ratio* = proj err / floor. Default locator: " + def + ".\n\n");

  struct Summary {
    std::string target, effect;
    double centre = 0, ratio = 0;
  };
  std::vector<Summary> summary;
  std::map<std::string, double> even_centre;  // per target, the default locator's even-light centre error
  const double t_start = bench::now_s();
  for (std::size_t s = 0; s < scenes.size(); ++s) {
    const Scene& sc = scenes[s];
    // Each locator on image_draws renders of the same poses with other noise: the centre
    // error is the RMS over all of them, the projection error the median, the floor that of
    // the first draw (the same views, the same noise level).
    std::vector<std::vector<Row>> per_draw;
    for (int d = 0; d < image_draws; ++d) {
      const RenderedSet set = render_set(camera, *sc.target, *sc.effect, views, 11 + s, static_cast<std::uint64_t>(d));
      std::vector<Row> rows;
      for (const std::string& name : locators) rows.push_back(run_locator(camera, *sc.target, set, name, d == 0 ? draws : 0));
      rows.push_back(run_opencv(camera, *sc.target, set, d == 0 ? draws : 0));
      per_draw.push_back(std::move(rows));
    }
    both("## " + sc.target->label + ": " + sc.effect->label + "\n\n"
         "| locator | grids found | centre err | proj err | floor (range of the draws) | ratio |\n"
         "|---|---|---|---|---|---|\n");
    std::vector<Row> rows = per_draw[0];
    for (std::size_t i = 0; i < rows.size(); ++i) {
      double sq = 0.0;
      int nd = 0;
      std::vector<double> proj;
      rows[i].found = rows[i].views = 0;
      for (const auto& draw : per_draw) {
        rows[i].found += draw[i].found;
        rows[i].views += draw[i].views;
        if (std::isfinite(draw[i].centre_rms_px)) {
          sq += draw[i].centre_rms_px * draw[i].centre_rms_px;
          ++nd;
        }
        proj.push_back(std::isfinite(draw[i].projection_px) ? draw[i].projection_px : INFINITY);
      }
      rows[i].centre_rms_px = nd > 0 ? std::sqrt(sq / nd) : std::nan("");
      const double m = bench::median(proj);
      rows[i].projection_px = std::isfinite(m) ? m : std::nan("");
    }
    for (const Row& r : rows) {
      const std::string label = r.name == def ? "**" + r.name + "** (default)" : r.name;
      both("| " + label + " | " + std::to_string(r.found) + "/" + std::to_string(r.views) + " | " +
           num(r.centre_rms_px, "%.4f") + " | " + num(r.projection_px, "%.4f") + " | " + num(r.floor_px, "%.4f") +
           (std::isfinite(r.floor_px) ? " (" + num(r.floor_lo_px, "%.4f") + "–" + num(r.floor_hi_px, "%.4f") + ")" : "") +
           " | " + times(r.ratio()) + " |\n");
      if (r.name == def) {
        summary.push_back({sc.target->label, sc.effect->label, r.centre_rms_px, r.ratio()});
        if (sc.effect->label == "even light") even_centre[sc.target->label] = r.centre_rms_px;
      }
    }
    both("\n");
    std::fprintf(stderr, "[%zu/%zu scenes, %.0f s]\n", s + 1, scenes.size(), bench::now_s() - t_start);
  }

  both("## Summary: the default locator (" + def + ")\n\n"
       "| target | stress | centre err | vs even light | proj err / floor |\n|---|---|---|---|---|\n");
  bool floor_goal = true, light_goal = true;
  for (const Summary& s : summary) {
    const double rel = s.centre / even_centre[s.target];
    both("| " + s.target + " | " + s.effect + " | " + num(s.centre, "%.4f") + " | " + times(rel) + " | " + times(s.ratio) + " |\n");
    if (s.effect != "even light" && !(s.ratio <= 1.5)) floor_goal = false;
    if ((s.effect == "vignetting 25% + gradient 20%" || s.effect == "vignetting 25% + linear gradient 20%") &&
        !(rel <= 1.3))
      light_goal = false;
  }
  both("\nGoals (issue 10): the default locator within 1.5x the floor on every stress scene: " +
       std::string(floor_goal ? "**met**" : "**not met**") +
       "; centre error under vignetting + gradient <= 1.3x even light: " +
       std::string(light_goal ? "**met**" : "**not met**") + ". Run time " + fmt(bench::now_s() - t_start, "%.0f") +
       " s.\n");
  return bench::write_report(out_path, md.str());
}

// Grid detection benchmark, in one process on the same images:
//  1. speed, as the `detect` CLI runs: every image is written to a file first and detection
//     reads it back (detect_grids_in_files, one thread), against cv::findCirclesGrid with
//     the polarity given (its time excludes reading). Scenes: dark, light and big dots, small
//     dots through a strong lens, 5 MP, and the 640x480 JPEG photographs of ../shared
//     (skipped with a message when absent). Per scene: the ratio to OpenCV with the default
//     locator and with `centroid` (read + candidates + polarity + ordering nearly alone), the
//     cost of --polarity auto over the polarity given, candidate search per megapixel, and
//     the stage split (the profile table, also written to docs/profile.md with --profile);
//  2. scale: the rendered 1280x1024 images with 1 and 2 threads, wall time, and a check
//     that the results are bit-identical;
//  3. accuracy: centre error of every locator against the truth on rendered perspective
//     sets, beside the inherent perspective bias of circle centres (region centroid minus
//     projected centre), so that it is clear how much is the locator and how much geometry.
// Every time is the best of --repeat runs per image (the machine may be busy); ratios are of
// sums over a scene's images.
//
//   detect_bench [--views N] [--repeat R] [--md FILE] [--profile FILE] [--keep DIR] [--speed-only | --threads-only]
// --keep DIR writes the scenes' images to DIR/<scene>/ and keeps them (e.g. to compare the
// CLI's output before and after a change); by default they go to a temporary folder.
#include <circlecal/batch.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/synth.hpp>

#include "bench_util.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <sys/resource.h>
#include <unistd.h>
#include <vector>

namespace {

using namespace circlecal;
using bench::fmt;
using bench::now_s;
using bench::to_cv;
using bench::median;
namespace fs = std::filesystem;

struct Scene {
  std::string label;
  CameraIntrinsics camera;
  GridSpec grid;
  double max_tilt_deg;
  double blur_px;
  Polarity polarity = Polarity::dark;
  double min_fill = 0.5, max_fill = 0.9;
};

struct RenderedSet {
  std::vector<RenderedView> views;
};

RenderedSet render_set(const Scene& s, int views, std::uint64_t seed) {
  PoseSamplingOptions po = bench::scene_poses(s, views, seed);
  ViewRenderOptions ro;
  ro.blur_sigma_px = s.blur_px;
  ro.noise.snr_db = 40;
  ro.depth = SampleDepth::u8;
  if (s.polarity == Polarity::light) std::swap(ro.dot_grey, ro.board_grey);
  RenderedSet set;
  std::uint64_t k = 0;
  for (const Pose& p : sample_board_poses(s.camera, s.grid, po)) {
    ro.noise.seed = seed * 7919 + (k++);
    set.views.push_back(render_grid_view(s.camera, p, s.grid, ro));
  }
  return set;
}

// A scene of the speed benchmark: image files of one grid and polarity.
struct FileScene {
  std::string label;
  GridPattern grid;
  Polarity polarity = Polarity::dark;
  std::vector<std::string> files;
  bool rendered = false;
};

// The best of `repeat` runs of f() (seconds).
template <typename F>
double best_of(int repeat, F&& f) {
  double best = 1e300;
  for (int r = 0; r < repeat; ++r) {
    const double t0 = now_s();
    f();
    best = std::min(best, now_s() - t0);
  }
  return best;
}

// One configuration of ours on one image: the best total and the stage split of that run.
struct Timed {
  double total_s = 1e300;
  GridTimings stages;
  GridObservation obs;
};

Timed run_ours(const std::string& path, const GridPattern& grid, Polarity polarity, const GridLocators& loc,
               int repeat) {
  GridDetectOptions opt;
  opt.candidates.polarity = polarity;
  BatchOptions batch;
  batch.threads = 1;
  Timed t;
  for (int r = 0; r < repeat; ++r) {
    const double t0 = now_s();
    std::vector<ImageDetection> d = detect_grids_in_files({path}, grid, opt, *loc.locator, loc.fallback.get(), batch);
    const double dt = now_s() - t0;
    if (dt < t.total_s) {
      t.total_s = dt;
      t.stages = d[0].observation.timings;
      t.obs = std::move(d[0].observation);
    }
  }
  return t;
}

struct SceneTimes {
  int images = 0, ours_found = 0, cv_found = 0, dots = 0;
  std::vector<double> radii;  // of every located dot: the candidate's major semi-axis
  double megapixels = 0.0;  // summed over the images
  double cv_s = 0.0, auto_default_s = 0.0, auto_centroid_s = 0.0, given_default_s = 0.0, given_centroid_s = 0.0;
  GridTimings stages;  // summed, --polarity auto with the default locator
  GridTimings given_stages;  // summed, the polarity given, centroid locator
};

SceneTimes time_scene(const FileScene& s, const GridLocators& def, const GridLocators& cen, int repeat) {
  SceneTimes t;
  const auto blob = bench::opencv_blob_detector(s.polarity);
  const int cv_flags = bench::opencv_grid_flags(s.grid.kind);
  auto add = [](GridTimings* sum, const GridTimings& g) {
    sum->read_s += g.read_s;
    sum->candidates_s += g.candidates_s;
    sum->polarity_s += g.polarity_s;
    sum->order_s += g.order_s;
    sum->locate_s += g.locate_s;
  };
  for (const std::string& f : s.files) {
    const GrayImage image = read_image(f);
    const cv::Mat m = to_cv(image);
    ++t.images;
    t.megapixels += 1e-6 * image.width * image.height;
    bool ok = false;
    t.cv_s += best_of(repeat, [&] {
      std::vector<cv::Point2f> centers;
      ok = cv::findCirclesGrid(m, cv::Size(s.grid.cols, s.grid.rows), centers, cv_flags, blob);
    });
    t.cv_found += ok;
    const Timed a = run_ours(f, s.grid, Polarity::automatic, def, repeat);
    t.auto_default_s += a.total_s;
    add(&t.stages, a.stages);
    t.ours_found += a.obs.found();
    if (a.obs.usable()) t.dots += a.obs.num_present();
    for (std::size_t k = 0; k < a.obs.dots.size(); ++k)
      if (a.obs.usable() && a.obs.present[k]) t.radii.push_back(a.obs.dots[k].ellipse.semi_axis_a_px);
    t.auto_centroid_s += run_ours(f, s.grid, Polarity::automatic, cen, repeat).total_s;
    t.given_default_s += run_ours(f, s.grid, s.polarity, def, repeat).total_s;
    const Timed g = run_ours(f, s.grid, s.polarity, cen, repeat);
    t.given_centroid_s += g.total_s;
    add(&t.given_stages, g.stages);
  }
  return t;
}

// Writes the rendered views of `s` as PNG files into dir (created).
std::vector<std::string> write_views(const RenderedSet& set, const fs::path& dir) {
  fs::create_directories(dir);
  std::vector<std::string> files;
  for (std::size_t k = 0; k < set.views.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "view_%02zu.png", k);
    files.push_back((dir / name).string());
    write_png(files.back(), set.views[k].image, SampleDepth::u8);
  }
  return files;
}

// ../shared/data/real (CIRCLECAL_DATA_DIR overrides its parent, as for the tests), or "".
fs::path real_data_dir() {
  const char* env = std::getenv("CIRCLECAL_DATA_DIR");
  const fs::path data = env && *env ? fs::path(env) : fs::path(CIRCLECAL_SOURCE_DIR) / ".." / "shared" / "data";
  std::error_code ec;
  return fs::is_directory(data / "real", ec) ? data / "real" : fs::path();
}

std::vector<std::string> files_in(const fs::path& dir, const std::string& ext) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ext) out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

// Same points, bit for bit.
bool identical(const std::vector<ImageDetection>& a, const std::vector<ImageDetection>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const GridObservation &p = a[i].observation, &q = b[i].observation;
    if (p.status != q.status || p.points_px.size() != q.points_px.size() || p.present != q.present) return false;
    for (std::size_t k = 0; k < p.points_px.size(); ++k)
      if (p.present[k] && p.points_px[k] != q.points_px[k]) return false;
  }
  return true;
}

// Scale: the images of `scene`, each 4 times, with 1 and 2 threads, the runs interleaved
// (1, 2, 1, 2, ...) so that both see the same machine; wall time and process CPU time of
// the best run of each, and whether the results are bit-identical.
std::string threads_table(const FileScene& scene, const GridLocators& loc, int repeat) {
  std::vector<std::string> files;
  for (int k = 0; k < 4; ++k) files.insert(files.end(), scene.files.begin(), scene.files.end());
  auto cpu_s = [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  };
  struct Best {
    double wall = 1e300, cpu = 0.0;
    std::vector<ImageDetection> results;
  } best[2];
  for (int r = 0; r < repeat; ++r)
    for (int k = 0; k < 2; ++k) {
      BatchOptions b;
      b.threads = k + 1;
      const double c0 = cpu_s(), t0 = now_s();
      std::vector<ImageDetection> out = detect_grids_in_files(files, scene.grid, {}, *loc.locator, loc.fallback.get(), b);
      const double wall = now_s() - t0, cpu = cpu_s() - c0;
      if (wall < best[k].wall) best[k] = {wall, cpu, std::move(out)};
    }
  std::string load = "?";
  if (std::FILE* f = std::fopen("/proc/loadavg", "r")) {
    char buf[64] = {};
    if (std::fgets(buf, sizeof buf, f)) load = std::string(buf).substr(0, std::string(buf).find(' '));
    std::fclose(f);
  }
  return "\n## Threads\n\n`detect_grids_in_files` over " + std::to_string(files.size()) + " images (" + scene.label +
         ", each 4 times), auto polarity, default locator, best of " + std::to_string(repeat) +
         " interleaved runs: 1 thread " + fmt(best[0].wall, "%.2f") + " s wall (" + fmt(best[0].cpu, "%.2f") +
         " s CPU), 2 threads " + fmt(best[1].wall, "%.2f") + " s wall (" + fmt(best[1].cpu, "%.2f") + " s CPU): **" +
         fmt(best[0].wall / best[1].wall, "%.2f") + "x** (target >= 1.8x on 2 cores; " +
         std::to_string(std::thread::hardware_concurrency()) + " hardware threads, load average " + load +
         " when it ended). Results with 1 and 2 threads: " +
         (identical(best[0].results, best[1].results) ? "bit-identical" : "**DIFFERENT**") + ".\n";
}

}  // namespace

int main(int argc, char** argv) {
  int views = 6, repeat = 3;
  bool accuracy = true, speed = true, threads_section = true;
  std::string md_path, profile_path, keep_dir;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--views" && a + 1 < argc) views = std::max(1, std::atoi(argv[++a]));
    else if (arg == "--repeat" && a + 1 < argc) repeat = std::max(1, std::atoi(argv[++a]));
    else if (arg == "--md" && a + 1 < argc) md_path = argv[++a];
    else if (arg == "--profile" && a + 1 < argc) profile_path = argv[++a];
    else if (arg == "--keep" && a + 1 < argc) keep_dir = argv[++a];
    else if (arg == "--speed-only") accuracy = false;
    else if (arg == "--threads-only") speed = accuracy = false;
    else {
      std::fprintf(stderr, "usage: detect_bench [--views N] [--repeat R] [--md FILE] [--profile FILE] [--keep DIR] [--speed-only | --threads-only]\n");
      return 2;
    }
  }
  std::ostringstream md, prof;
  auto both = [&](const std::string& s) {
    std::fputs(s.c_str(), stdout);
    std::fflush(stdout);
    md << s;
  };
  const fs::path dir = !keep_dir.empty() ? fs::path(keep_dir)
                                         : fs::temp_directory_path() / ("detect_bench_" + std::to_string(getpid()));
  const CameraIntrinsics cam = bench::centred_camera(1280, 1024, 1100, {-0.2, 0.05, 0, 0, 0});
  const CameraIntrinsics barrel = bench::centred_camera(1280, 1024, 800, {-0.35, 0.14, 0.0008, -0.0005, -0.025});
  struct Rendered {
    std::string id;
    Scene scene;
  };
  const std::vector<Rendered> rendered = {
      {"dark12x9", {"1280x1024, symmetric 12x9, dark", cam, {GridKind::symmetric, 12, 9, 0.02, 0.006}, 40.0, 0.7}},
      {"light4x11",
       {"1280x1024, asymmetric 4x11, light dots", cam, {GridKind::asymmetric, 4, 11, 0.03, 0.01}, 40.0, 0.7,
        Polarity::light}},
      {"big9x7",
       {"1280x1024, symmetric 9x7, big dots, tilt <= 60 deg", cam, {GridKind::symmetric, 9, 7, 0.03, 0.0135}, 60.0,
        0.8, Polarity::dark, 0.8, 0.95}},
      {"barrel14x10",
       {"1280x1024, symmetric 14x10, small dots, strong barrel lens", barrel, {GridKind::symmetric, 14, 10, 0.02, 0.004},
        40.0, 0.6}},
      {"5mp20x15",
       {"2592x1944 (5 MP), symmetric 20x15, dark", bench::centred_camera(2592, 1944, 2300, {-0.2, 0.05, 0, 0, 0}),
        {GridKind::symmetric, 20, 15, 0.02, 0.006}, 40.0, 0.8}},
  };
  std::vector<FileScene> scenes;
  for (const Rendered& r : rendered) {
    FileScene f;
    f.label = r.scene.label;
    f.grid = r.scene.grid;
    f.polarity = r.scene.polarity;
    f.files = write_views(render_set(r.scene, views, 11), dir / r.id);
    f.rendered = true;
    scenes.push_back(f);
    if (!speed) break;  // the threads need the first scene only
  }
  std::string notes;
  const fs::path real = speed ? real_data_dir() : fs::path("-");
  if (real.empty()) {
    notes += "- ../shared/data/real not found (set CIRCLECAL_DATA_DIR): the photographs' scenes are skipped.\n";
    std::fprintf(stderr, "detect_bench: ../shared/data/real not found (set CIRCLECAL_DATA_DIR): skipping the photographs\n");
  } else if (speed) {
    scenes.push_back({"640x480 JPEG photographs, BoofCV circle_regular (../shared), symmetric 10x8, dark",
                      {GridKind::symmetric, 10, 8}, Polarity::dark,
                      files_in(real / "boofcv-sony-hx5v" / "circle_regular", ".jpg")});
    scenes.push_back({"1280x720 JPEG photograph, Kalibr (../shared), symmetric 7x5, dark", {GridKind::symmetric, 7, 5},
                      Polarity::dark, files_in(real / "kalibr-circlegrid", ".jpg")});
  }

  const GridLocators def = make_grid_locators("");
  const GridLocators cen = make_grid_locators("centroid");
  both("# Detection benchmark\n\nGenerated by `bench/detect_bench` (" + std::to_string(views) +
       " rendered views per scene, 40 dB, 8-bit, lens blur, written as PNG files; the photographs of ../shared as "
       "they are). *Ours* is what `calib_circles detect --threads 1` does per image: read the file, find the "
       "candidates, decide the polarity, order, locate (detect_grids_in_files with one thread; the process's own "
       "start-up, about 0.1 s of dynamic linking of the Debian OpenCV's libraries, is not included). OpenCV is "
       "cv::findCirclesGrid on the decoded image with the polarity given (SimpleBlobDetector with blobColor set, "
       "minArea 10, maxArea 10^6), reading excluded. Times are the best of " + std::to_string(repeat) +
       " runs per image, summed over the scene's images; ratios are ours / OpenCV in this run.\n\n");
  if (speed) {
    both("## Speed against cv::findCirclesGrid (1 thread)\n\n");
    both("| scene | images | found: ours / OpenCV | OpenCV ms | ours ms (auto, default locator) | ratio | ours ms (auto, "
         "centroid) | ratio | auto / given (default) | auto / given (centroid) | candidates ms/MP (given) | candidates + "
         "polarity ms/MP (auto) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    prof << "# Where detection's time goes\n\nGenerated by `bench/detect_bench --profile docs/profile.md`: per image, "
            "ms (the mean over the scene's images of the best of " << repeat
         << " runs), `calib_circles detect --threads 1 --polarity auto` with the default locator ("
         << default_locator_name()
         << "). *read*: reading and decoding the file; *candidates*: find_dot_candidates for the polarity used; "
            "*polarity*: with --polarity auto, the search and ordering of the polarity tried first and not kept "
            "(dark, on a light-dot image); *ordering*: order_grid; *locating*: the sub-pixel locator on every dot. "
            "OpenCV: cv::findCirclesGrid on the same image in the same run.\n\n"
            "| scene | MP | dots | dot radius px (median major semi-axis) | read | candidates | polarity | ordering | "
            "locating | locating µs/dot | total | OpenCV |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    double worst_default = 0.0, worst_centroid = 0.0, worst_auto = 0.0, worst_cand = 0.0;
    for (const FileScene& s : scenes) {
      if (s.files.empty()) {
        notes += "- " + s.label + ": no images found, skipped.\n";
        continue;
      }
      const SceneTimes t = time_scene(s, def, cen, repeat);
      const double rd = t.auto_default_s / t.cv_s, rc = t.auto_centroid_s / t.cv_s;
      const double ad = t.auto_default_s / t.given_default_s, ac = t.auto_centroid_s / t.given_centroid_s;
      const double cmp = 1e3 * t.given_stages.candidates_s / t.megapixels;
      const double cpa = 1e3 * (t.stages.candidates_s + t.stages.polarity_s) / t.megapixels;
      worst_default = std::max(worst_default, rd);
      worst_centroid = std::max(worst_centroid, rc);
      worst_auto = std::max(worst_auto, std::max(ad, ac));
      worst_cand = std::max(worst_cand, std::max(cmp, cpa));
      both("| " + s.label + " | " + std::to_string(t.images) + " | " + std::to_string(t.ours_found) + " / " +
           std::to_string(t.cv_found) + " | " + fmt(1e3 * t.cv_s, "%.1f") + " | " + fmt(1e3 * t.auto_default_s, "%.1f") +
           " | " + fmt(rd, "%.2f") + " | " + fmt(1e3 * t.auto_centroid_s, "%.1f") + " | " + fmt(rc, "%.2f") + " | " +
           fmt(ad, "%.2f") + " | " + fmt(ac, "%.2f") + " | " + fmt(cmp, "%.1f") + " | " + fmt(cpa, "%.1f") + " |\n");
      const double n = t.images;
      const GridTimings& g = t.stages;
      prof << "| " << s.label << " | " << fmt(t.megapixels / n, "%.2f") << " | " << fmt(t.dots / n, "%.0f") << " | "
           << fmt(median(t.radii), "%.0f") << " | "
           << fmt(1e3 * g.read_s / n, "%.1f") << " | " << fmt(1e3 * g.candidates_s / n, "%.1f") << " | "
           << fmt(1e3 * g.polarity_s / n, "%.1f") << " | " << fmt(1e3 * g.order_s / n, "%.1f") << " | "
           << fmt(1e3 * g.locate_s / n, "%.1f") << " | " << (t.dots ? fmt(1e6 * g.locate_s / t.dots, "%.0f") : "-")
           << " | " << fmt(1e3 * t.auto_default_s / n, "%.1f") << " | " << fmt(1e3 * t.cv_s / n, "%.1f") << " |\n";
    }
    both("\nTargets, worst scene: detection (auto, default locator) " + fmt(worst_default, "%.2f") +
         "x OpenCV (target <= 0.5x, goal 0.25x); with the centroid locator " + fmt(worst_centroid, "%.2f") +
         "x; automatic polarity " + fmt(worst_auto, "%.2f") + "x a given one (target <= 1.2x); candidate search " +
         fmt(worst_cand, "%.1f") + " ms/MP (target <= 8).\n");
    if (!notes.empty()) both("\n" + notes);

  }
  if (threads_section) both(threads_table(scenes.front(), def, repeat));
  if (keep_dir.empty()) {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  int rc = 0;
  if (!profile_path.empty()) rc = bench::write_report(profile_path, prof.str());
  else if (speed) std::fputs(("\n" + prof.str()).c_str(), stdout);

  // Accuracy per locator on perspective sets, beside the geometric bias.
  if (!accuracy) return std::max(rc, bench::write_report(md_path, md.str()));
  both("\n## Centre error against the truth on rendered perspective sets\n\n");
  const std::vector<Scene> acc_scenes = {
      {"tilt <= 60 deg, r ~ 8-20 px, blur 0.7", bench::centred_camera(1280, 1024, 1100, {-0.3, 0.1, 0, 0, 0}),
       {GridKind::symmetric, 9, 7, 0.025, 0.007}, 60.0, 0.7},
      {"tilt <= 60 deg, r ~ 8-20 px, sharp", bench::centred_camera(1280, 1024, 1100, {-0.3, 0.1, 0, 0, 0}),
       {GridKind::symmetric, 9, 7, 0.025, 0.007}, 60.0, 0.0},
  };
  both("RMS over all dots of all views, px. *vs centroid*: against the true area centroid of each dot's image "
       "(the locator's own error, for centroid-type quantities; for ellipse-centre locators the ellipse centre "
       "differs from the area centroid only under lens distortion, by far less than the bias). *vs projected*: "
       "against the projection of the circle's 3-D centre, which is what a calibration that ignores the bias "
       "consumes.\n\n");
  both("| scene | locator | found | vs centroid | vs projected | bias (centroid - projected) |\n|---|---|---|---|---|---|\n");
  for (const Scene& s : acc_scenes) {
    const RenderedSet set = render_set(s, views, 23);
    double bias_sq = 0.0;
    int bias_n = 0;
    for (const RenderedView& v : set.views)
      for (const RenderedDot& d : v.dots) {
        bias_sq += (d.region_centroid_px - d.projected_center_px).squaredNorm();
        ++bias_n;
      }
    for (const std::string& name : locator_names()) {
      GridDetectOptions opt;
      const GridLocators locators = make_grid_locators(name);
      double sq_c = 0.0, sq_p = 0.0;
      int n = 0, found = 0;
      for (const RenderedView& v : set.views) {
        const GridObservation obs = detect_grid(v.image, s.grid, opt, *locators.locator, locators.fallback.get());
        if (!obs.found()) continue;
        ++found;
        // The order is canonical up to the pattern's symmetry: match each point to its truth
        // by nearest region centroid.
        for (const Eigen::Vector2d& p : obs.points_px) {
          const RenderedDot* best = &v.dots.front();
          for (const RenderedDot& d : v.dots)
            if ((d.region_centroid_px - p).norm() < (best->region_centroid_px - p).norm()) best = &d;
          sq_c += (p - best->region_centroid_px).squaredNorm();
          sq_p += (p - best->projected_center_px).squaredNorm();
          ++n;
        }
      }
      both("| " + s.label + " | " + name + " | " + std::to_string(found) + "/" + std::to_string(set.views.size()) +
           " | " + (n ? fmt(std::sqrt(sq_c / n), "%.4f") : "-") + " | " + (n ? fmt(std::sqrt(sq_p / n), "%.4f") : "-") +
           " | " + fmt(std::sqrt(bias_sq / std::max(1, bias_n)), "%.4f") + " |\n");
    }
  }
  return std::max(rc, bench::write_report(md_path, md.str()));
}

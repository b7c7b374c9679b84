// Candidate dots in whole images: real photographs, rendered views with exact truth, and
// bad input.
#include <circlecal/camera.hpp>
#include <circlecal/dots.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/synth.hpp>

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace circlecal;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;

const std::string kReal = test::real_data_dir_or_empty();

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// What a set of candidates says about a grid in it, without ground truth.
struct GridTally {
  int candidates = 0;
  int similar = 0;        // radius within [0.5, 2] x the median radius
  int cluster = 0;        // largest set linked by similar size (factor 1.6) and distance < 5 radii
  int duplicates = 0;     // pairs of similar size closer than the larger radius
  int oversized = 0;      // cluster members with over 1.8 x the median area of their linked neighbours
};

GridTally tally(const std::vector<DotCandidate>& dots) {
  GridTally t;
  const int n = static_cast<int>(dots.size());
  t.candidates = n;
  std::vector<double> radii;
  for (const auto& d : dots) radii.push_back(d.hint.radius_px);
  const double m = median(radii);
  for (double r : radii) t.similar += (r >= 0.5 * m && r <= 2.0 * m);
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int i) { return parent[i] == i ? i : parent[i] = find(parent[i]); };
  std::vector<std::vector<int>> links(n);
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const double ra = dots[a].hint.radius_px, rb = dots[b].hint.radius_px;
      const double d = (dots[a].hint.center_px - dots[b].hint.center_px).norm();
      const double ratio = std::max(ra, rb) / std::min(ra, rb);
      if (ratio < 2.5 && d < std::max(ra, rb)) ++t.duplicates;
      if (ratio < 1.6 && d < 5.0 * std::max(ra, rb)) {
        parent[find(a)] = find(b);
        links[a].push_back(b);
        links[b].push_back(a);
      }
    }
  }
  std::map<int, int> size;
  for (int i = 0; i < n; ++i) ++size[find(i)];
  int root = -1;
  for (const auto& [r, s] : size) {
    if (s > t.cluster) t.cluster = s, root = r;
  }
  for (int i = 0; i < n; ++i) {
    if (find(i) != root || links[i].empty()) continue;
    std::vector<double> areas;
    for (int j : links[i]) areas.push_back(dots[j].area_px);
    if (dots[i].area_px > 1.8 * median(areas)) ++t.oversized;
  }
  return t;
}

void expect_sorted(const std::vector<DotCandidate>& dots) {
  for (std::size_t i = 1; i < dots.size(); ++i) {
    const Vector2d& a = dots[i - 1].hint.center_px;
    const Vector2d& b = dots[i].hint.center_px;
    ASSERT_TRUE(a.y() < b.y() || (a.y() == b.y() && a.x() <= b.x())) << "not sorted at " << i;
  }
}

struct RealSet {
  const char* name;
  std::vector<std::string> files;
  int dots;
  int clutter_allowance;  // similar-size candidates beyond the grid's (measured: 1, 6, 0)
};

std::vector<RealSet> real_sets() {
  RealSet regular{"circle_regular", {}, 80, 3}, hexagonal{"circle_hexagonal", {}, 336, 9},
      kalibr{"kalibr", {kReal + "kalibr-circlegrid/testImageCircleGrid.jpg"}, 35, 2};
  for (int i = 0; i <= 5; ++i)
    regular.files.push_back(kReal + "boofcv-sony-hx5v/circle_regular/image0000" + std::to_string(i) + ".jpg");
  for (int i = 1; i <= 7; ++i)
    hexagonal.files.push_back(kReal + "boofcv-sony-hx5v/circle_hexagonal/image0" + std::to_string(i) + ".jpg");
  return {regular, hexagonal, kalibr};
}

void check_real(const RealSet& set, const GrayImage& image, const std::string& file, Polarity options_polarity,
                Polarity expected) {
  DotCandidateOptions o;
  o.polarity = options_polarity;
  const DotCandidateResult r = find_dot_candidates(image, o);
  const GridTally t = tally(r.dots);
  SCOPED_TRACE(file);
  expect_sorted(r.dots);
  // Every grid dot, linked into one cluster of similar dots, and little else of that size.
  EXPECT_GE(t.cluster, set.dots);
  EXPECT_LE(t.cluster, set.dots + 2);
  EXPECT_GE(t.similar, set.dots);
  EXPECT_LE(t.similar, set.dots + set.clutter_allowance);
  EXPECT_EQ(t.duplicates, 0);
  EXPECT_EQ(t.oversized, 0);  // no two dots merged into one
  for (const auto& d : r.dots) EXPECT_EQ(d.hint.polarity, expected);
}

TEST(DotCandidatesReal, EveryGridDotInEveryPhotograph) {
  CIRCLECAL_SKIP_WITHOUT_REAL_DATA();
  for (const RealSet& set : real_sets()) {
    for (const std::string& file : set.files) {
      const GrayImage image = read_image(file);
      check_real(set, image, file, Polarity::automatic, Polarity::dark);
    }
  }
}

TEST(DotCandidatesReal, InvertedPhotographsGiveLightDots) {
  CIRCLECAL_SKIP_WITHOUT_REAL_DATA();
  // The same photographs as negatives: automatic polarity must pick light dots, and the
  // explicit polarity must find them too.
  for (const RealSet& set : real_sets()) {
    for (std::size_t i = 0; i < set.files.size(); i += 3) {
      GrayImage image = read_image(set.files[i]);
      for (float& v : image.pixels) v = 255.0f - v;
      check_real(set, image, set.files[i] + " (negative)", Polarity::automatic, Polarity::light);
      check_real(set, image, set.files[i] + " (negative)", Polarity::light, Polarity::light);
    }
  }
}

// ---------------------------------------------------------------------------------------
// Rendered views: strong distortion, tilt, both polarities, dot radii 4..80 px, noise,
// blur and an illumination ramp.

CameraIntrinsics distorted_camera(int w = 1280, int h = 1024) {
  CameraIntrinsics c;
  c.model = CameraModel::opencv5;
  c.width = w;
  c.height = h;
  // Strong barrel distortion (15% at the corners), monotonic far beyond the image, so the
  // board never folds back into view.
  const double f = 0.78 * w;
  c.params = {f, f, (w - 1) / 2.0 + 7.0, (h - 1) / 2.0 - 5.0, -0.28, 0.09, 0.001, -0.002, 0.0};
  return c;
}

// Multiplies the image by a smooth ramp from 0.4 (one corner) to 1.0 (the opposite one).
void illumination_ramp(GrayImage* image) {
  const double span = image->width + image->height - 2.0;
  for (int y = 0; y < image->height; ++y)
    for (int x = 0; x < image->width; ++x) {
      const double t = span > 0 ? (x + y) / span : 0.0;
      const double s = 0.4 + 0.6 * (0.5 - 0.5 * std::cos(kPi * t));
      image->at(x, y) = static_cast<float>(image->at(x, y) * s);
    }
}

// Area-equivalent radius of a dot's image.
double image_radius(const CameraIntrinsics& cam, const Pose& pose, const Vector3d& centre, double radius_m) {
  double twice = 0.0;
  const int n = 64;
  Vector2d prev = *project(cam, transform(pose, centre + Vector3d(radius_m, 0, 0)));
  for (int k = 1; k <= n; ++k) {
    const double t = 2.0 * kPi * k / n;
    const Vector2d p = *project(cam, transform(pose, centre + radius_m * Vector3d(std::cos(t), std::sin(t), 0)));
    twice += prev.x() * p.y() - p.x() * prev.y();
    prev = p;
  }
  return std::sqrt(std::abs(0.5 * twice) / kPi);
}

struct Scene {
  const char* name;
  GridSpec grid;
  PoseSamplingOptions poses;
};

struct RenderStats {
  int views = 0, dots = 0, found = 0, clutter = 0;
  double min_radius = 1e9, max_radius = 0.0, max_axis_ratio = 0.0, max_error = 0.0;
};

void check_rendered(const Scene& scene, bool light_dots, RenderStats* stats) {
  const CameraIntrinsics cam = distorted_camera();
  const std::vector<Pose> poses = sample_board_poses(cam, scene.grid, scene.poses);
  ASSERT_EQ(poses.size(), static_cast<std::size_t>(scene.poses.count)) << scene.name;
  const auto object = grid_object_points(scene.grid);
  for (std::size_t v = 0; v < poses.size(); ++v) {
    ViewRenderOptions ro;
    ro.dot_grey = light_dots ? 210.0 : 40.0;
    ro.board_grey = light_dots ? 40.0 : 210.0;
    ro.background_grey = 110.0;
    ro.blur_sigma_px = 0.8;
    ro.noise.snr_db = 40.0;
    ro.noise.seed = 7 + v;
    ro.depth = SampleDepth::float32;
    ro.max_sagitta_px = 1e-3;
    RenderedView view = render_grid_view(cam, poses[v], scene.grid, ro);
    ASSERT_EQ(view.dots.size(), object.size());
    illumination_ramp(&view.image);
    quantize(&view.image, SampleDepth::u8);
    const DotCandidateResult r = find_dot_candidates(view.image, DotCandidateOptions{});
    expect_sorted(r.dots);
    ++stats->views;
    std::vector<char> used(r.dots.size(), 0);
    for (std::size_t i = 0; i < view.dots.size(); ++i) {
      const RenderedDot& d = view.dots[i];
      if (!d.in_frame) continue;
      const double radius = image_radius(cam, poses[v], object[i], scene.grid.radius_m);
      stats->min_radius = std::min(stats->min_radius, radius);
      stats->max_radius = std::max(stats->max_radius, radius);
      ++stats->dots;
      int best = -1;
      double best_d = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < r.dots.size(); ++k) {
        const double dist = (r.dots[k].hint.center_px - d.region_centroid_px).norm();
        if (dist < best_d) best_d = dist, best = static_cast<int>(k);
      }
      const bool ok = best >= 0 && best_d < 0.5 * radius;
      EXPECT_TRUE(ok) << scene.name << (light_dots ? " light" : " dark") << " view " << v << " dot " << i << " at "
                      << d.region_centroid_px.transpose() << " r " << radius << ": nearest candidate " << best_d;
      if (ok) {
        ++stats->found;
        used[best] = 1;
        const Ellipse& e = r.dots[best].ellipse;
        stats->max_axis_ratio = std::max(stats->max_axis_ratio, e.semi_axis_a_px / e.semi_axis_b_px);
        stats->max_error = std::max(stats->max_error, best_d / radius);
        EXPECT_EQ(r.dots[best].hint.polarity, light_dots ? Polarity::light : Polarity::dark);
        EXPECT_NEAR(r.dots[best].hint.radius_px, radius, 0.25 * radius + 1.0);
      }
    }
    for (char u : used) stats->clutter += !u;
  }
}

TEST(DotCandidatesRendered, EveryDotUnderDistortionTiltNoiseBlurAndUnevenLight) {
  const double r = 1.0 / 2.4;  // hexagonal: gap 0.2 diameters
  std::vector<Scene> scenes;
  {
    Scene s{"small symmetric", {GridKind::symmetric, 24, 18, 0.01, 0.003}, {}};
    s.poses.count = 2;
    s.poses.max_tilt_deg = 40.0;
    s.poses.min_fill = 0.40;
    s.poses.max_fill = 0.45;
    s.poses.seed = 3;
    scenes.push_back(s);
  }
  {
    Scene s{"close hexagonal", {GridKind::hexagonal, 14, 12, 0.012, 0.012 * r}, {}};
    s.poses.count = 2;
    s.poses.max_tilt_deg = 60.0;
    s.poses.min_fill = 0.3;
    s.poses.max_fill = 0.6;
    s.poses.seed = 5;
    scenes.push_back(s);
  }
  {
    Scene s{"asymmetric", {GridKind::asymmetric, 4, 11, 0.01, 0.0035}, {}};
    s.poses.count = 2;
    s.poses.max_tilt_deg = 60.0;
    s.poses.min_fill = 0.4;
    s.poses.max_fill = 0.7;
    s.poses.seed = 9;
    scenes.push_back(s);
  }
  {
    Scene s{"large symmetric", {GridKind::symmetric, 4, 3, 0.04, 0.0135}, {}};
    s.poses.count = 2;
    s.poses.max_tilt_deg = 60.0;
    s.poses.min_fill = 0.6;
    s.poses.max_fill = 0.8;
    s.poses.seed = 11;
    scenes.push_back(s);
  }
  for (const Scene& scene : scenes) {
    for (bool light : {false, true}) {
      RenderStats stats;
      check_rendered(scene, light, &stats);
      std::cout << "[ rendered ] " << scene.name << (light ? " light" : " dark") << ": " << stats.found << "/"
                << stats.dots << " dots in " << stats.views << " views, radius " << stats.min_radius << ".."
                << stats.max_radius << " px, axis ratio up to " << stats.max_axis_ratio << ", centre error up to "
                << stats.max_error << " radii, clutter " << stats.clutter << "\n";
    }
  }
}

// ---------------------------------------------------------------------------------------

TEST(DotCandidatesRendered, SeventyDegreeTilt) {
  // Dots seen as ellipses of axis ratio ~3, both polarities, with the illumination ramp.
  const CameraIntrinsics cam = distorted_camera();
  const GridSpec grid{GridKind::symmetric, 9, 7, 0.02, 0.006};
  const auto object = grid_object_points(grid);
  Pose pose;
  pose.rotation_rad = Vector3d(70.0 * kPi / 180.0, 0.0, 0.0);
  pose.translation_m = Vector3d(0.0, 0.0, 0.33) - rotation_matrix(pose.rotation_rad) * Vector3d(0.08, 0.06, 0.0);
  for (bool light : {false, true}) {
    ViewRenderOptions ro;
    ro.dot_grey = light ? 210.0 : 40.0;
    ro.board_grey = light ? 40.0 : 210.0;
    ro.blur_sigma_px = 0.8;
    ro.noise.snr_db = 40.0;
    ro.depth = SampleDepth::float32;
    ro.max_sagitta_px = 1e-3;
    RenderedView view = render_grid_view(cam, pose, grid, ro);
    ASSERT_EQ(view.dots.size(), object.size());
    illumination_ramp(&view.image);
    quantize(&view.image, SampleDepth::u8);
    const DotCandidateResult r = find_dot_candidates(view.image, DotCandidateOptions{});
    int in_frame = 0;
    double max_ratio = 0.0;
    for (std::size_t i = 0; i < view.dots.size(); ++i) {
      if (!view.dots[i].in_frame) continue;
      ++in_frame;
      const double radius = image_radius(cam, pose, object[i], grid.radius_m);
      double best = 1e9;
      const DotCandidate* match = nullptr;
      for (const auto& c : r.dots) {
        const double d = (c.hint.center_px - view.dots[i].region_centroid_px).norm();
        if (d < best) best = d, match = &c;
      }
      ASSERT_NE(match, nullptr);
      EXPECT_LT(best, 0.5 * radius) << "dot " << i;
      max_ratio = std::max(max_ratio, match->ellipse.semi_axis_a_px / match->ellipse.semi_axis_b_px);
    }
    EXPECT_GE(in_frame, 50);
    EXPECT_GT(max_ratio, 2.7);  // the view is as steep as meant
  }
}

TEST(DotCandidates, ClutterDoesNotWinThePolarity) {
  // A small grid and many more blobs of the other polarity, of all sizes, scattered at
  // random: automatic polarity must still pick the grid's, and find all of it.
  const CameraIntrinsics cam = distorted_camera();
  const GridSpec grid{GridKind::symmetric, 5, 4, 0.02, 0.006};
  PoseSamplingOptions po;
  po.count = 1;
  po.min_fill = 0.3;
  po.max_fill = 0.35;
  po.max_tilt_deg = 30.0;
  const Pose pose = sample_board_poses(cam, grid, po).at(0);
  for (bool light_dots : {false, true}) {
    ViewRenderOptions ro;
    ro.dot_grey = light_dots ? 220.0 : 30.0;
    ro.board_grey = light_dots ? 30.0 : 220.0;
    ro.background_grey = 128.0;
    ro.blur_sigma_px = 0.8;
    ro.noise.snr_db = 40.0;
    RenderedView view = render_grid_view(cam, pose, grid, ro);
    ASSERT_EQ(view.dots.size(), 20u);
    // 300 blobs of the opposite polarity, radius 3..20 px, where they touch no dot.
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> ux(0.0, cam.width - 1.0), uy(0.0, cam.height - 1.0), ur(3.0, 20.0);
    int painted = 0;
    while (painted < 300) {
      const Vector2d c(ux(rng), uy(rng));
      const double rad = ur(rng);
      bool clear = c.x() > rad + 3 && c.y() > rad + 3 && c.x() < cam.width - rad - 3 && c.y() < cam.height - rad - 3;
      for (const RenderedDot& d : view.dots) clear = clear && (d.region_centroid_px - c).norm() > rad + 40.0;
      if (!clear) continue;
      ++painted;
      for (int y = static_cast<int>(c.y() - rad); y <= static_cast<int>(c.y() + rad) + 1; ++y)
        for (int x = static_cast<int>(c.x() - rad); x <= static_cast<int>(c.x() + rad) + 1; ++x)
          if (std::hypot(x - c.x(), y - c.y()) <= rad) view.image.at(x, y) = light_dots ? 5.0f : 250.0f;
    }
    const DotCandidateResult r = find_dot_candidates(view.image, DotCandidateOptions{});
    ASSERT_FALSE(r.dots.empty());
    EXPECT_EQ(r.dots[0].hint.polarity, light_dots ? Polarity::light : Polarity::dark);
    for (const RenderedDot& d : view.dots) {
      double best = 1e9;
      for (const auto& c : r.dots) best = std::min(best, (c.hint.center_px - d.region_centroid_px).norm());
      EXPECT_LT(best, 2.0) << "dot at " << d.region_centroid_px.transpose();
    }
  }
}

TEST(DotCandidates, OneDotFromTinyToAQuarterOfTheImage) {
  for (double radius : {3.3, 5.0, 40.0, 118.0}) {
    for (bool light : {false, true}) {
      DiskRenderOptions o;
      o.width = 640;
      o.height = 480;
      o.center_px = {300.3, 250.6};
      o.radius_px = radius;
      o.dot_grey = light ? 200.0 : 40.0;
      o.background_grey = light ? 40.0 : 200.0;
      o.blur_sigma_px = 0.8;
      o.noise.snr_db = 40.0;
      o.depth = SampleDepth::u8;
      const DotCandidateResult r = find_dot_candidates(render_disk(o), DotCandidateOptions{});
      ASSERT_EQ(r.dots.size(), 1u) << "radius " << radius;
      const DotCandidate& d = r.dots[0];
      EXPECT_LT((d.hint.center_px - o.center_px).norm(), 0.05 * radius + 0.1) << "radius " << radius;
      EXPECT_NEAR(d.hint.radius_px, radius, 0.05 * radius + 0.5) << "radius " << radius;
      EXPECT_NEAR(d.area_px, kPi * radius * radius, 0.1 * kPi * radius * radius + 4.0) << "radius " << radius;
      EXPECT_EQ(d.hint.polarity, light ? Polarity::light : Polarity::dark);
    }
  }
}

TEST(DotCandidates, RadiusLimitsAndExplicitPolarity) {
  DiskRenderOptions o;
  o.width = 200;
  o.height = 200;
  o.center_px = {100.2, 99.7};
  o.radius_px = 20.0;
  o.depth = SampleDepth::u8;
  const GrayImage img = render_disk(o);  // dark dot on a light background
  DotCandidateOptions opt;
  EXPECT_EQ(find_dot_candidates(img, opt).dots.size(), 1u);
  opt.min_radius_px = 25.0;
  EXPECT_TRUE(find_dot_candidates(img, opt).dots.empty());
  opt.min_radius_px = 3.0;
  opt.max_radius_px = 15.0;
  EXPECT_TRUE(find_dot_candidates(img, opt).dots.empty());
  opt.max_radius_px = 0.0;
  opt.polarity = Polarity::light;
  EXPECT_TRUE(find_dot_candidates(img, opt).dots.empty());
  opt.polarity = Polarity::dark;
  EXPECT_EQ(find_dot_candidates(img, opt).dots.size(), 1u);
}

TEST(DotCandidates, InvalidOptions) {
  std::string why;
  EXPECT_TRUE(DotCandidateOptions{}.IsValid(&why)) << why;
  auto bad = [](auto change) {
    DotCandidateOptions o;
    change(o);
    std::string w;
    EXPECT_FALSE(o.IsValid(&w));
    EXPECT_FALSE(w.empty());
    const DotCandidateResult r = find_dot_candidates(GrayImage(64, 64, 100.0f), o);
    EXPECT_TRUE(r.dots.empty());
    EXPECT_FALSE(r.message.empty());
  };
  bad([](DotCandidateOptions& o) { o.min_radius_px = 0.5; });
  bad([](DotCandidateOptions& o) { o.min_radius_px = std::nan(""); });
  bad([](DotCandidateOptions& o) { o.max_radius_px = 2.0; });
  bad([](DotCandidateOptions& o) { o.min_fill = 1.2; });
  bad([](DotCandidateOptions& o) { o.min_convexity = 0.0; });
  bad([](DotCandidateOptions& o) { o.max_axis_ratio = 0.5; });
  bad([](DotCandidateOptions& o) { o.min_contrast = 0.0; });
  bad([](DotCandidateOptions& o) { o.max_ellipse_mismatch = -0.1; });
}

TEST(DotCandidates, BadImagesGiveNoCandidatesAndNoCrash) {
  EXPECT_TRUE(find_dot_candidates(GrayImage(), DotCandidateOptions{}).dots.empty());
  EXPECT_FALSE(find_dot_candidates(GrayImage(), DotCandidateOptions{}).message.empty());
  EXPECT_TRUE(find_dot_candidates(GrayImage(1, 1, 7.0f), DotCandidateOptions{}).dots.empty());
  EXPECT_TRUE(find_dot_candidates(GrayImage(13, 2, 7.0f), DotCandidateOptions{}).dots.empty());
  EXPECT_TRUE(find_dot_candidates(GrayImage(640, 480, 128.0f), DotCandidateOptions{}).dots.empty());
  EXPECT_TRUE(find_dot_candidates(GrayImage(640, 480, 255.0f), DotCandidateOptions{}).dots.empty());
  EXPECT_TRUE(find_dot_candidates(GrayImage(640, 480, 1e9f), DotCandidateOptions{}).dots.empty());
  GrayImage nan(640, 480, std::numeric_limits<float>::quiet_NaN());
  EXPECT_TRUE(find_dot_candidates(nan, DotCandidateOptions{}).dots.empty());
  GrayImage mismatched(64, 64, 1.0f);
  mismatched.pixels.resize(10);
  EXPECT_TRUE(find_dot_candidates(mismatched, DotCandidateOptions{}).dots.empty());
  // Non-finite pixels around a dot read as black: the dot is still found.
  DiskRenderOptions o;
  o.width = 160;
  o.height = 120;
  o.center_px = {80.4, 60.2};
  o.radius_px = 12.0;
  o.depth = SampleDepth::u8;
  GrayImage img = render_disk(o);
  for (int y = 0; y < img.height; ++y) {
    img.at(3, y) = std::numeric_limits<float>::quiet_NaN();
    img.at(150, y) = std::numeric_limits<float>::infinity();
    img.at(151, y) = -std::numeric_limits<float>::infinity();
  }
  const DotCandidateResult r = find_dot_candidates(img, DotCandidateOptions{});
  ASSERT_EQ(r.dots.size(), 1u);
  EXPECT_LT((r.dots[0].hint.center_px - o.center_px).norm(), 0.3);
}

TEST(DotCandidates, HundredThousandSpecksInBoundedTime) {
  // Hang guard, not a speed test: the whole image is specks, many merging into random
  // clusters, at every pyramid level.
  GrayImage img(1000, 1000, 200.0f);
  std::mt19937 rng(11);
  for (int k = 0; k < 100000; ++k) {
    const int x = static_cast<int>(rng() % 999), y = static_cast<int>(rng() % 999);
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) img.at(x + dx, y + dy) = 20.0f;
  }
  GrayImage lattice(1000, 1000, 200.0f);  // 111,000 separate specks
  for (int y = 0; y + 1 < 1000; y += 3)
    for (int x = 0; x + 1 < 1000; x += 3)
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) lattice.at(x + dx, y + dy) = 20.0f;
  for (const GrayImage* im : {&img, &lattice}) {
    const auto t0 = std::chrono::steady_clock::now();
    const DotCandidateResult r = find_dot_candidates(*im, DotCandidateOptions{});
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(s, 2.0);
    EXPECT_LT(r.dots.size(), 1000u);
  }
}

TEST(DotCandidates, DeterministicAndIndependentOfThreadCount) {
  CIRCLECAL_SKIP_WITHOUT_REAL_DATA();
  // Results are compared exactly.
  const GrayImage image = read_image(kReal + "boofcv-sony-hx5v/circle_hexagonal/image03.jpg");
  // OpenCV's own parallel loops (box filter, resize) with its default threads, then with one.
  const int threads = cv::getNumThreads();
  const DotCandidateResult many = find_dot_candidates(image, DotCandidateOptions{});
  cv::setNumThreads(1);
  const DotCandidateResult one = find_dot_candidates(image, DotCandidateOptions{});
  const DotCandidateResult again = find_dot_candidates(image, DotCandidateOptions{});
  cv::setNumThreads(threads);
  ASSERT_GT(one.dots.size(), 300u);
  ASSERT_EQ(one.dots.size(), many.dots.size());
  ASSERT_EQ(one.dots.size(), again.dots.size());
  for (std::size_t i = 0; i < one.dots.size(); ++i) {
    for (const DotCandidateResult* other : {&many, &again}) {
      EXPECT_EQ(one.dots[i].hint.center_px, other->dots[i].hint.center_px);
      EXPECT_EQ(one.dots[i].hint.radius_px, other->dots[i].hint.radius_px);
      EXPECT_EQ(one.dots[i].ellipse.angle_rad, other->dots[i].ellipse.angle_rad);
      EXPECT_EQ(one.dots[i].area_px, other->dots[i].area_px);
    }
  }
}

}  // namespace

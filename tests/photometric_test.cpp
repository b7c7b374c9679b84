// Photometric stress in the renderer (synth.hpp, PhotometricOptions): each effect measured
// on the rendered image against the same view rendered without it.
#include <circlecal/error.hpp>
#include <circlecal/synth.hpp>
#include <circlecal/truth.hpp>

#include "synth/render_internal.hpp"
#include "test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numeric>

namespace {

using namespace circlecal;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;

// A fronto-parallel board under a pinhole camera: dots of radius f r / z = 6 px, 24 px
// apart, the board (margin 1 m) filling the image.
struct FrontoScene {
  CameraIntrinsics camera{CameraModel::pinhole, 321, 241, {300.0, 300.0, 160.0, 120.0}};
  GridSpec grid{GridKind::symmetric, 4, 3, 0.04, 0.01};
  double z = 0.5;
  Pose pose() const {
    Pose p;
    p.translation_m = Vector3d(-0.06, -0.04, z);  // grid centre (0.06, 0.04) on the axis
    return p;
  }
  double radius_px() const { return camera.params[0] * grid.radius_m / z; }
  ViewRenderOptions options() const {
    ViewRenderOptions o;
    o.depth = SampleDepth::float32;
    o.board_margin_m = 1.0;
    return o;
  }
  RenderedView render(const PhotometricOptions& p, SampleDepth depth = SampleDepth::float32) const {
    ViewRenderOptions o = options();
    o.depth = depth;
    o.photometric = p;
    return render_grid_view(camera, pose(), grid, o);
  }
};

unsigned long long fnv1a(const GrayImage& image) {
  unsigned long long h = 1469598103934665603ULL;
  for (float v : image.pixels) {
    unsigned int bits;
    std::memcpy(&bits, &v, sizeof bits);
    for (int k = 0; k < 4; ++k) {
      h ^= (bits >> (8 * k)) & 0xffu;
      h *= 1099511628211ULL;
    }
  }
  return h;
}

double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

TEST(Photometric, DefaultsAreOffAndBitIdenticalToTheRendererWithout) {
  EXPECT_FALSE(PhotometricOptions{}.any());
  EXPECT_TRUE(PhotometricOptions{}.IsValid(nullptr));
  // Hashes of these three renders taken with the renderer before PhotometricOptions existed
  // (commit 62de17a, same build flags): the default path must not have changed one bit.
  CameraIntrinsics cam{CameraModel::opencv5, 320, 240, {300, 300, 159.5, 119.5, -0.2, 0.05, 0.001, -0.0005, 0.0}};
  GridSpec grid{*parse_grid_size("symmetric:5x4", nullptr)};
  grid.spacing_m = 0.03;
  grid.radius_m = 0.009;
  PoseSamplingOptions po;
  po.count = 2;
  po.max_tilt_deg = 40;
  po.seed = 3;
  const auto poses = sample_board_poses(cam, grid, po);
  ASSERT_EQ(poses.size(), 2u);
  const unsigned long long expected[3] = {0xd22b6f6712f3248aULL, 0x98eec0fcd19d4bf0ULL, 0xd99e7487138fd375ULL};
  for (int variant = 0; variant < 3; ++variant) {
    ViewRenderOptions ro;
    if (variant == 1) {
      ro.blur_sigma_px = 0.8;
      ro.noise.snr_db = 30;
      ro.noise.seed = 9;
    }
    if (variant == 2) {
      ro.depth = SampleDepth::float32;
      ro.noise.snr_db = 40;
    }
    const RenderedView v = render_grid_view(cam, poses[variant % 2], grid, ro);
    ASSERT_EQ(v.dots.size(), 20u);
    EXPECT_EQ(fnv1a(v.image), expected[variant]) << "variant " << variant;
  }
}

TEST(Photometric, IsValidRejectsAbsurdValues) {
  auto valid = [](auto set) {
    PhotometricOptions p;
    set(p);
    std::string why;
    const bool ok = p.IsValid(&why);
    EXPECT_EQ(ok, why.empty()) << why;
    return ok;
  };
  EXPECT_FALSE(valid([](PhotometricOptions& p) { p.gamma = -1.0; }));
  EXPECT_FALSE(valid([](PhotometricOptions& p) { p.gamma = 0.0; }));
  EXPECT_FALSE(valid([](PhotometricOptions& p) { p.vignetting = 1.0; }));
  EXPECT_FALSE(valid([](PhotometricOptions& p) { p.vignetting = -0.1; }));
  EXPECT_FALSE(valid([](PhotometricOptions& p) { p.jpeg_quality = 101; }));
  EXPECT_FALSE(valid([](PhotometricOptions& p) { p.jpeg_quality = -5; }));
  EXPECT_FALSE(valid([](PhotometricOptions& p) { p.gain = 0.0; }));
  EXPECT_FALSE(valid([](PhotometricOptions& p) { p.gradient = 1.5; }));
  EXPECT_FALSE(valid([](PhotometricOptions& p) { p.defocus_radius_px = -1.0; }));
  EXPECT_FALSE(valid([](PhotometricOptions& p) { p.print_texture = std::nan(""); }));
  EXPECT_TRUE(valid([](PhotometricOptions& p) {
    p.vignetting = 0.25;
    p.gradient = 0.2;
    p.gamma = 0.45;
    p.jpeg_quality = 75;
    p.defocus_radius_px = 2.0;
    p.gain = 1.5;
    p.print_texture = 0.03;
  }));
  // The renderer refuses invalid options with an invalid view, never a half-stressed image.
  const FrontoScene s;
  PhotometricOptions bad;
  bad.gamma = -2.0;
  EXPECT_TRUE(s.render(bad).dots.empty());
}

TEST(Photometric, TruthIsGeometricAndUnchanged) {
  const FrontoScene s;
  PhotometricOptions p;
  p.vignetting = 0.3;
  p.gradient = 0.2;
  p.gamma = 0.45;
  p.print_texture = 0.05;
  p.defocus_radius_px = 2.0;
  p.jpeg_quality = 80;
  const RenderedView plain = s.render({}), stressed = s.render(p);
  ASSERT_EQ(plain.dots.size(), stressed.dots.size());
  for (std::size_t i = 0; i < plain.dots.size(); ++i) {
    EXPECT_EQ(plain.dots[i].region_centroid_px, stressed.dots[i].region_centroid_px);
    EXPECT_EQ(plain.dots[i].projected_center_px, stressed.dots[i].projected_center_px);
  }
}

TEST(Photometric, VignettingIsQuadraticAndReachesItsValueAtTheCorners) {
  const FrontoScene s;
  PhotometricOptions p;
  p.vignetting = 0.25;
  const GrayImage plain = s.render({}).image, dark = s.render(p).image;
  const double cx = 0.5 * (plain.width - 1), cy = 0.5 * (plain.height - 1);
  const double corner2 = cx * cx + cy * cy;
  double worst = 0.0;
  for (int y = 0; y < plain.height; ++y)
    for (int x = 0; x < plain.width; ++x) {
      const double ratio = dark.at(x, y) / plain.at(x, y);
      const double expect = 1.0 - 0.25 * ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / corner2;
      worst = std::max(worst, std::abs(ratio - expect));
    }
  EXPECT_LT(worst, 1e-6);
  const int w = plain.width - 1, h = plain.height - 1;
  const std::pair<int, int> corners[] = {{0, 0}, {w, 0}, {0, h}, {w, h}};
  for (auto [x, y] : corners)
    EXPECT_NEAR(dark.at(x, y) / plain.at(x, y), 0.75, 1e-6) << x << "," << y;
  EXPECT_NEAR(dark.at(160, 120) / plain.at(160, 120), 1.0, 1e-7);  // the image centre
}

TEST(Photometric, LinearGradientIsOneRampThroughTheBoardCentre) {
  const FrontoScene s;
  PhotometricOptions p;
  p.gradient = 0.2;
  p.gradient_folded = false;
  const RenderedView plain = s.render({}), lit = s.render(p);
  const double d_px = 2.0 * s.radius_px();
  // The light's slope is the same (20% per diameter, one sign) across every dot of row 0.
  for (int col = 0; col < s.grid.cols; ++col) {
    const Vector2d c = plain.dots[static_cast<std::size_t>(col)].projected_center_px;
    const int y = static_cast<int>(std::lround(c.y()));
    const int x0 = static_cast<int>(std::lround(c.x() - 0.4 * d_px)), x1 = static_cast<int>(std::lround(c.x() + 0.4 * d_px));
    const double slope = (lit.image.at(x1, y) / plain.image.at(x1, y) - lit.image.at(x0, y) / plain.image.at(x0, y)) /
                         (x1 - x0);
    EXPECT_NEAR(slope * d_px, 0.2, 2e-3) << "column " << col;
  }
}

TEST(Photometric, GradientIsTwentyPercentPerDotDiameterAcrossEveryDot) {
  const FrontoScene s;
  PhotometricOptions p;
  p.gradient = 0.2;  // along the board's x axis = the image's x axis here
  const RenderedView plain = s.render({}), lit = s.render(p);
  const double d_px = 2.0 * s.radius_px();
  const double gap_px = s.camera.params[0] * s.grid.spacing_m / s.z;
  for (int col = 0; col < s.grid.cols; ++col) {
    const Vector2d c = plain.dots[static_cast<std::size_t>(col)].projected_center_px;  // row 0
    const int y = static_cast<int>(std::lround(c.y()));
    // Least-squares slope of the light (ratio of the images) across the dot's diameter.
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int n = 0;
    for (int x = static_cast<int>(std::ceil(c.x() - 0.5 * d_px)); x <= c.x() + 0.5 * d_px; ++x) {
      const double r = lit.image.at(x, y) / plain.image.at(x, y);
      sx += x;
      sy += r;
      sxx += double(x) * x;
      sxy += x * r;
      ++n;
    }
    const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    const double sign = col % 2 == 0 ? 1.0 : -1.0;  // folded: neighbours alternate
    EXPECT_NEAR(slope * d_px, 0.2 * sign, 2e-4) << "column " << col;
    // The dot's centre is mid-ramp: there the light is the mean, 1.
    const double at_center = (sy - slope * (sx - c.x() * n)) / n;
    EXPECT_NEAR(at_center, 1.0, 1e-4) << "column " << col;
  }
  // Bounded: within 1 +- 0.2 (gap / 2) / d everywhere on the board.
  double lo = 1e9, hi = -1e9;
  for (std::size_t i = 0; i < plain.image.pixels.size(); ++i) {
    const double r = lit.image.pixels[i] / plain.image.pixels[i];
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  EXPECT_NEAR(hi, 1.0 + 0.2 * 0.5 * gap_px / d_px, 2e-3);
  EXPECT_NEAR(lo, 1.0 - 0.2 * 0.5 * gap_px / d_px, 2e-3);
}

TEST(Photometric, FoldedRampIsContinuousAndZeroAtEachCentre) {
  const std::vector<double> centers = {0.0, 1.0, 3.0};
  EXPECT_DOUBLE_EQ(synth_detail::folded_ramp(centers, 1.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(synth_detail::folded_ramp(centers, 1.0, 3.0), 0.0);
  EXPECT_DOUBLE_EQ(synth_detail::folded_ramp(centers, 1.0, 0.25), 0.25);   // slope +1 about centre 0
  EXPECT_DOUBLE_EQ(synth_detail::folded_ramp(centers, 1.0, 1.5), -0.5);    // slope -1 about centre 1
  EXPECT_DOUBLE_EQ(synth_detail::folded_ramp(centers, 1.0, 3.5), 0.5);     // +1 about centre 2
  EXPECT_DOUBLE_EQ(synth_detail::folded_ramp(centers, 1.0, -0.75), -0.25); // beyond: folds at -0.5
  double worst_jump = 0.0;
  for (double u = -3.0; u < 6.0; u += 1e-3)
    worst_jump = std::max(worst_jump, std::abs(synth_detail::folded_ramp(centers, 1.0, u + 1e-3) -
                                               synth_detail::folded_ramp(centers, 1.0, u)));
  EXPECT_LT(worst_jump, 1.0001e-3);  // Lipschitz 1: no step anywhere
}

TEST(Photometric, GammaMapsKnownGreys) {
  const FrontoScene s;
  for (double gamma : {0.45, 2.2}) {
    PhotometricOptions p;
    p.gamma = gamma;
    const GrayImage plain = s.render({}).image, g = s.render(p).image;
    double worst = 0.0;
    for (std::size_t i = 0; i < plain.pixels.size(); ++i)
      worst = std::max(worst, std::abs(g.pixels[i] - 255.0 * std::pow(plain.pixels[i] / 255.0, gamma)));
    EXPECT_LT(worst, 1e-3) << gamma;
    // The board grey (210) at the image centre, away from the dots.
    ASSERT_NEAR(plain.at(160, 5), 210.0, 1e-4);
    EXPECT_NEAR(g.at(160, 5), 255.0 * std::pow(210.0 / 255.0, gamma), 1e-3) << gamma;
  }
}

TEST(Photometric, GainSaturatesAtTheTopOfTheRange) {
  const FrontoScene s;
  PhotometricOptions p;
  p.gain = 1.5;
  const GrayImage plain = s.render({}).image, bright = s.render(p).image;
  int clipped = 0, expected_clipped = 0;
  double worst = 0.0;
  for (std::size_t i = 0; i < plain.pixels.size(); ++i) {
    const double want = std::min(255.0, 1.5 * plain.pixels[i]);
    worst = std::max(worst, std::abs(bright.pixels[i] - want));
    clipped += bright.pixels[i] == 255.0f;
    expected_clipped += 1.5 * plain.pixels[i] >= 255.0;
  }
  EXPECT_LT(worst, 1e-3);
  EXPECT_EQ(clipped, expected_clipped);
  EXPECT_GT(clipped, static_cast<int>(plain.pixels.size() / 2));  // the 210 board saturates
  EXPECT_EQ(*std::max_element(bright.pixels.begin(), bright.pixels.end()), 255.0f);
}

TEST(Photometric, PillboxKernelIsTheExactDisk) {
  for (double radius : {0.3, 1.0, 2.5, 4.2}) {
    int size = 0;
    const std::vector<double> k = synth_detail::pillbox_kernel(radius, &size);
    const int h = size / 2;
    EXPECT_EQ(size, 2 * std::max(0, static_cast<int>(std::ceil(radius - 0.5))) + 1) << radius;
    double sum = 0.0, mx = 0.0;
    for (int y = -h; y <= h; ++y)
      for (int x = -h; x <= h; ++x) {
        const double v = k[static_cast<std::size_t>(y + h) * size + (x + h)];
        sum += v;
        mx += v * x;
      }
    EXPECT_NEAR(sum, 1.0, 1e-12) << radius;  // exact areas over pi r^2: no renormalisation
    EXPECT_NEAR(mx, 0.0, 1e-14) << radius;
    // Each value against a brute-force area: 200 x 200 sub-pixel samples per pixel.
    double worst = 0.0;
    for (int y = -h; y <= h; ++y)
      for (int x = -h; x <= h; ++x) {
        int inside = 0;
        for (int j = 0; j < 200; ++j)
          for (int i = 0; i < 200; ++i) {
            const double px = x - 0.5 + (i + 0.5) / 200.0, py = y - 0.5 + (j + 0.5) / 200.0;
            inside += px * px + py * py <= radius * radius;
          }
        const double area = inside / 40000.0;  // px^2
        const double kernel_area = k[static_cast<std::size_t>(y + h) * size + (x + h)] * kPi * radius * radius;
        worst = std::max(worst, std::abs(area - kernel_area));
      }
    EXPECT_LT(worst, 5e-4) << radius;  // px^2; the sampling itself errs by ~1e-4
    // The outermost pixel of the middle row is reached, the one beyond is not.
    if (h > 0) {
      EXPECT_GT(k[static_cast<std::size_t>(h) * size + size - 1], 0.0) << radius;
    }
  }
  // A step edge spreads over exactly the disk's extent.
  GrayImage edge(41, 9);
  for (int y = 0; y < 9; ++y)
    for (int x = 0; x < 41; ++x) edge.at(x, y) = x <= 20 ? 0.0f : 100.0f;  // edge at x = 20.5
  defocus_blur(&edge, 3.0);
  for (int x = 0; x < 41; ++x) {
    const double v = edge.at(x, 4);
    const double dist = std::abs(x - 20.5);
    if (dist > 3.5) {
      EXPECT_TRUE(std::abs(v) < 1e-4 || std::abs(v - 100.0) < 1e-4) << x << ": " << v;
    }
    if (dist < 3.0) {
      EXPECT_TRUE(v > 1e-3 && v < 100.0 - 1e-3) << x << ": " << v;
    }
  }
  EXPECT_NEAR(edge.at(20, 4) + edge.at(21, 4), 100.0, 1e-4);  // antisymmetric about the edge
}

TEST(Photometric, JpegChangesTheImageByABoundedAmount) {
  const FrontoScene s;
  const GrayImage plain = s.render({}, SampleDepth::u8).image;
  double mean_abs[2] = {0, 0};
  const int qualities[2] = {95, 75};
  for (int q = 0; q < 2; ++q) {
    PhotometricOptions p;
    p.jpeg_quality = qualities[q];
    const GrayImage jpeg = s.render(p, SampleDepth::u8).image;
    double sum = 0.0, worst = 0.0;
    for (std::size_t i = 0; i < plain.pixels.size(); ++i) {
      const double d = std::abs(jpeg.pixels[i] - plain.pixels[i]);
      EXPECT_EQ(jpeg.pixels[i], std::round(jpeg.pixels[i]));  // 8-bit levels
      sum += d;
      worst = std::max(worst, d);
    }
    mean_abs[q] = sum / plain.pixels.size();
    EXPECT_GT(mean_abs[q], 0.0) << qualities[q];
    EXPECT_LT(mean_abs[q], q == 0 ? 1.0 : 2.5) << qualities[q];
    EXPECT_LT(worst, q == 0 ? 30.0 : 60.0) << qualities[q];
  }
  EXPECT_GT(mean_abs[1], mean_abs[0]);  // lower quality, larger error
}

TEST(Photometric, PrintTextureHasItsAmplitudeOnTheBoardOnly) {
  const FrontoScene s;
  PhotometricOptions p;
  p.print_texture = 0.04;
  const GrayImage plain = s.render({}).image, textured = s.render(p).image;
  std::vector<double> rel;
  for (std::size_t i = 0; i < plain.pixels.size(); ++i) rel.push_back(textured.pixels[i] / plain.pixels[i] - 1.0);
  const double mean = std::accumulate(rel.begin(), rel.end(), 0.0) / rel.size();
  EXPECT_LT(std::abs(mean), 0.01);
  EXPECT_NEAR(rms(rel), 0.04, 0.008);
  // Smooth (band-limited): neighbouring pixels almost equal.
  double num = 0.0, den = 0.0;
  for (int y = 0; y < plain.height; ++y)
    for (int x = 0; x + 1 < plain.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * plain.width + x;
      num += rel[i] * rel[i + 1];
      den += rel[i] * rel[i];
    }
  EXPECT_GT(num / den, 0.7);
  // Reproducible by seed, different for another seed.
  EXPECT_EQ(fnv1a(s.render(p).image), fnv1a(textured));
  p.texture_seed = 2;
  EXPECT_NE(fnv1a(s.render(p).image), fnv1a(textured));
  // The background outside the board is not printed paper.
  FrontoScene small = s;
  PhotometricOptions q;
  q.print_texture = 0.04;
  ViewRenderOptions o = small.options();
  o.board_margin_m = 0.02;
  const GrayImage bare = render_grid_view(small.camera, small.pose(), small.grid, o).image;
  o.photometric = q;
  const GrayImage bare_textured = render_grid_view(small.camera, small.pose(), small.grid, o).image;
  EXPECT_EQ(bare.at(2, 2), 90.0f);
  EXPECT_EQ(bare_textured.at(2, 2), bare.at(2, 2));
  EXPECT_NE(bare_textured.at(160, 120), bare.at(160, 120));
}

TEST(Photometric, TiltedDistortedBoardCoordinatesMatchTheProjection) {
  // The board coordinates behind the gradient and the texture: projecting them back lands
  // on the pixel (bilinear between exact nodes 4 px apart, as the renderer uses them).
  CameraIntrinsics cam{CameraModel::opencv5, 400, 300, {350, 350, 199.5, 149.5, -0.2, 0.05, 0.001, -0.0005, 0.0}};
  Pose pose;
  pose.rotation_rad = Vector3d(0.6, -0.3, 0.2);
  pose.translation_m = Vector3d(-0.05, -0.03, 0.5);
  std::vector<Vector2d> xy;
  std::vector<unsigned char> ok;
  ASSERT_TRUE(synth_detail::board_coordinates(cam, pose, 4, &xy, &ok));
  double worst = 0.0;
  int n = 0;
  for (int y = 0; y < cam.height; y += 7)
    for (int x = 0; x < cam.width; x += 5) {
      const std::size_t k = static_cast<std::size_t>(y) * cam.width + x;
      if (!ok[k]) continue;
      const auto q = project(cam, transform(pose, Vector3d(xy[k].x(), xy[k].y(), 0.0)));
      ASSERT_TRUE(q.has_value());
      worst = std::max(worst, (*q - Vector2d(x, y)).norm());
      ++n;
    }
  EXPECT_GT(n, 3000);
  EXPECT_LT(worst, 0.05);  // a 0.05 px shift of the light: 3e-4 of it at 20% per 30 px
}

TEST(CliRenderStress, WritesTheSettingsIntoTruth) {
  test::TempDir dir;
  const auto r = test::run_app("render grid --out '" + dir.file("set") +
                               "' --grid symmetric:4x3 --spacing-m 0.03 --radius-m 0.008 --views 1 --size 320x240 "
                               "--vignetting 0.25 --gradient 0.2,90 --gamma 0.45 --gain 1.2 --print-texture 0.02 "
                               "--defocus-radius 1.5 --jpeg-quality 90 --seed 4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const RenderTruth t = read_truth(dir.file("set/truth.json"));
  EXPECT_EQ(t.photometric.vignetting, 0.25);
  EXPECT_EQ(t.photometric.gradient, 0.2);
  EXPECT_EQ(t.photometric.gradient_angle_deg, 90.0);
  EXPECT_EQ(t.photometric.gamma, 0.45);
  EXPECT_EQ(t.photometric.gain, 1.2);
  EXPECT_EQ(t.photometric.print_texture, 0.02);
  EXPECT_EQ(t.photometric.texture_seed, 4u);
  EXPECT_EQ(t.photometric.defocus_radius_px, 1.5);
  EXPECT_EQ(t.photometric.jpeg_quality, 90);
}

TEST(TruthPhotometric, OldFilesReadAsNoStressAndBadValuesNameTheFile) {
  test::TempDir dir;
  RenderTruth t;
  t.camera = CameraIntrinsics{CameraModel::pinhole, 64, 48, {50.0, 50.0, 31.5, 23.5}};
  t.grid = GridSpec{GridKind::symmetric, 3, 3, 0.03, 0.008};
  t.photometric.gamma = 0.45;
  const std::string path = dir.file("truth.json");
  write_truth(path, t);
  auto rewrite = [&](const std::string& from, const std::string& to) {
    std::ifstream in(path);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    std::ofstream(path) << text;
  };
  EXPECT_EQ(read_truth(path).photometric.gamma, 0.45);
  rewrite("\"gamma\": 0.45", "\"gamma\": -1.0");
  try {
    read_truth(path);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("photometric: gamma"), std::string::npos) << what;
  }
  rewrite("\"photometric\"", "\"not_photometric\"");  // a file written before the stress existed
  EXPECT_FALSE(read_truth(path).photometric.any());
}

TEST(CliRenderStress, RejectsAbsurdValuesWithExitTwoAndWritesNothing) {
  test::TempDir dir;
  const std::string base = "render grid --grid symmetric:4x3 --spacing-m 0.03 --radius-m 0.008 --views 1 --size 320x240 ";
  const std::pair<const char*, const char*> cases[] = {
      {"--gamma -1", "--gamma"},        {"--vignetting 1", "--vignetting"}, {"--jpeg-quality 101", "--jpeg-quality"},
      {"--jpeg-quality 0", "--jpeg-quality"}, {"--gradient 1.5", "gradient"},  {"--gradient 0.2,x", "--gradient"},
      {"--gain 0", "--gain"},           {"--defocus-radius -2", "--defocus-radius"},
      {"--print-texture 0.9", "--print-texture"}};
  int k = 0;
  for (const auto& [args, name] : cases) {
    const std::string out = dir.file("set" + std::to_string(k++));
    const auto r = test::run_app(base + "--out '" + out + "' " + args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.err;
    EXPECT_NE(r.err.find(name), std::string::npos) << args << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << args;
  }
}

}  // namespace
